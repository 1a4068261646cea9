// SCRATCH: two systems on the sweep packing, both stepping WhenAsked (rings
// beyond 65,536), A with the history written back by plain stores, B by
// streaming stores (DEM_AB_NT=1), or through the same copies with plain
// stores (2), or as A (0: A/A); A, B, B, A.
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench_registry.h"
#include "bench_support.h"
#include "pair_forces.h"

namespace dem::bench {
namespace {

void abBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  const char* spec = std::getenv("DEM_AB_NT");
  const int nt = spec ? std::atoi(spec) : 1;
  System a = warmedUpSystem(sweepPacking(n), 0);
  System b = warmedUpSystem(sweepPacking(n), 0);
  std::vector<double> ratios, na, nb;
  const auto updates = [&] { return a.refreshCount() + a.rebuildCount() + b.refreshCount() + b.rebuildCount(); };
  a.step(), b.step();
  const double particles = static_cast<double>(a.particles().size());
  for (auto _ : state) {
    const auto before = updates();
    detail::scratch_nt_history = 0;
    const double ta = secondsOf([&] { a.step(); });
    detail::scratch_nt_history = nt;
    const double tb = secondsOf([&] { b.step(); }) + secondsOf([&] { b.step(); });
    detail::scratch_nt_history = 0;
    const double ta2 = secondsOf([&] { a.step(); });
    if (updates() != before) continue;
    na.push_back(1e9 * (ta + ta2) / (2 * particles)), nb.push_back(1e9 * tb / (2 * particles));
    ratios.push_back(nb.back() / na.back());
  }
  const auto& pa = a.particles();
  const auto& pb = b.particles();
  const std::size_t words = 4 * pa.size();
  state.counters["same_bits"] = std::memcmp(pa.positionRecords(), pb.positionRecords(), words * 8) == 0 &&
                                std::memcmp(pa.velocityRecords(), pb.velocityRecords(), words * 8) == 0;
  if (ratios.empty()) return state.SkipWithError("no clean iteration");
  state.counters["ratio"] = median(ratios);
  state.counters["ns_a"] = median(na);
  state.counters["ns_b"] = median(nb);
  state.counters["used"] = static_cast<double>(ratios.size());
}

}  // namespace

void registerScratchAbBenchmarks() {
  for (std::int64_t n : {15000, 128000, 512000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("ab_scratch/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   abBenchmark, n, threads)
          ->Iterations(n < 100000 ? 400 : 60)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
