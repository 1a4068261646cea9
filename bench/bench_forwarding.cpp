// The fused step with the results of far pairs forwarded to their gather
// (core/forwarded_results.h) against the same step without, timed in pairs:
// two systems on the same large sweep packing, one forwarding as by default,
// the other never, stepped in turn (without, with, with, without) in each
// iteration; `forwarding_ratio` is the median of the iterations' ratios of cost per
// particle-step, with over without (below 1: forwarding pays). Iterations in
// which a list was refreshed or searched during a timed span are left out
// (`used` counts the rest). In pairs for the reason of size_ratio: on these
// VMs a step's cost drifts by up to a factor of two within minutes.
#include <limits>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"
#include "forwarded_results.h"

namespace dem::bench {
namespace {

void forwardingRatioBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System without = warmedUpSystem(sweepPacking(n), 0);
  System with = warmedUpSystem(sweepPacking(n), 0);
  without.setFarResultsForwarding(std::numeric_limits<std::size_t>::max(), kForwardDistance);
  // Both keep their pair forces in the force list: forwarding alone (the
  // rings, which need it, have ring_ratio).
  without.setPairForcesKept(System::PairForces::EveryStep);
  with.setPairForcesKept(System::PairForces::EveryStep);
  const double particles = static_cast<double>(with.particles().size());
  const PairedSteps paired = stepInPairs(state, without, with);
  if (!setPairedCounters(state, paired, particles, "forwarding_ratio", "ns_without", "ns_with")) return;
  // What forwarding costs besides: its memory, and finding the entries again
  // (at every new force list), timed here on its own.
  for (const MemoryPart& part : with.memoryBreakdown())
    if (part.what == "forwarded_results")
      state.counters["bytes_per_particle"] = static_cast<double>(part.bytes) / particles;
  ForwardedResults found;
  std::vector<double> finds;
  for (int k = 0; k < 5; ++k)
    finds.push_back(secondsOf([&] { found.find(with.pairs(), with.particles().size(), kForwardDistance); }));
  state.counters["find_ms"] = 1e3 * median(finds);
  state.counters["forwarded_share"] =
      static_cast<double>(found.owner.size()) / static_cast<double>(with.pairs().partner_slot.size());
}

}  // namespace

void registerForwardingBenchmarks() {
  for (std::int64_t n : {128000, 512000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(
          ("forwarding_ratio/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
          forwardingRatioBenchmark, n, threads)
          ->Iterations(iterationsFor(4.0 * static_cast<double>(n), 1.0, 40))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
