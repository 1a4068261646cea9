// SCRATCH: two large systems stepped in turn, A without forwarding far
// results, B with it (distance DEM_AB_FWD, default kForwardDistance);
// `ratio` the median of B's step over A's. DEM_AB_FWD=0: B without too (A/A).
#include <algorithm>
#include <chrono>
#include <cstring>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"
#include "forwarded_results.h"
#include "fused_step.h"

namespace dem::bench {
namespace {


void abBenchmark(benchmark::State& state, std::int64_t large, std::int64_t threads) {
  useThreads(threads);
  const char* spec = std::getenv("DEM_AB_FWD");
  const std::size_t distance = spec ? static_cast<std::size_t>(std::atol(spec)) : kForwardDistance;
  const std::size_t never = std::numeric_limits<std::size_t>::max();
  System a = warmedUpSystem(sweepPacking(large), 0);
  System b = warmedUpSystem(sweepPacking(large), 0);
  (void)never;
  if (spec) a.setFarResultsForwarding(65536, distance), b.setFarResultsForwarding(65536, distance);
  // SCRATCH 4: both forward; B keeps its slot results in a ring of DEM_AB_RING slots (one thread).
  const char* ring_spec = std::getenv("DEM_AB_RING");
  const std::size_t ahead = ring_spec ? static_cast<std::size_t>(std::atol(ring_spec)) : 0;
  const double n = static_cast<double>(a.particles().size());
  std::vector<double> ratios, na, nb;
  const auto updates = [&] { return a.refreshCount() + a.rebuildCount() + b.refreshCount() + b.rebuildCount(); };
  a.step(), b.step();
  for (auto _ : state) {
    const auto before = updates();
    scratch_ring_slots = 0;
    const double ta = secondsOf([&] { a.step(); });
    scratch_ring_slots = ahead;
    const double tb = secondsOf([&] { b.step(); });
    const double tb2 = secondsOf([&] { b.step(); });
    scratch_ring_slots = 0;
    const double ta2 = secondsOf([&] { a.step(); });
    if (updates() != before) continue;
    na.push_back(1e9 * (ta + ta2) / (2 * n)), nb.push_back(1e9 * (tb + tb2) / (2 * n));
    ratios.push_back(nb.back() / na.back());
  }
  // The ring's bits: both systems took the same steps from the same state.
  {
    const auto& pa = a.particles();
    const auto& pb = b.particles();
    const std::size_t words = 4 * pa.size();
    state.counters["same_bits"] = std::memcmp(pa.positionRecords(), pb.positionRecords(), words * 8) == 0 &&
                                  std::memcmp(pa.velocityRecords(), pb.velocityRecords(), words * 8) == 0;
  }
  if (ratios.empty()) return state.SkipWithError("no clean iteration");
  state.counters["ratio"] = median(ratios);
  state.counters["ns_a"] = median(na);
  state.counters["ns_b"] = median(nb);
  state.counters["used"] = static_cast<double>(ratios.size());
  for (const MemoryPart& part : b.memoryBreakdown())
    if (part.what == "forwarded_results") state.counters["fwd_bytes_per_particle"] = static_cast<double>(part.bytes) / n;
  // What finding the entries again costs (at each new force list).
  ForwardedResults fw;
  std::vector<double> finds;
  for (int k = 0; k < 5; ++k) finds.push_back(secondsOf([&] { fw.find(b.pairs(), b.particles().size(), distance ? distance : kForwardDistance); }));
  state.counters["find_ms"] = 1e3 * median(finds);
  state.counters["forwarded_share"] = static_cast<double>(fw.owner.size()) / static_cast<double>(b.pairs().partner_slot.size());
}

}  // namespace

void registerScratchAbBenchmarks() {
  for (std::int64_t n : {128000, 512000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("ab_scratch/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   abBenchmark, n, threads)
          ->Iterations(60)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
