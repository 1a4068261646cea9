// Full steps from 2k to 1M spheres, on packings tiled from the 30k one: where
// the step stops fitting in cache, and how two threads scale with size.
// sweep_fused runs the same steps with the two passes fused block by block
// (System::setFusedPasses), to show what that saves at each size.
#include <string>

#include "bench_registry.h"
#include "bench_support.h"

namespace dem::bench {
namespace {

void sweepBenchmark(benchmark::State& state, std::int64_t target, std::int64_t threads, bool fused) {
  useThreads(threads);
  System system = warmedUpSystem(sweepPacking(target), 0);
  system.setFusedPasses(fused);
  const double loop_s = timedLoop(state, [&] { system.step(); });
  setParticleCounters(state, system.particles().size(), loop_s);
  state.counters["rebuilds"] = static_cast<double>(system.rebuildCount() - 1);
}

}  // namespace

void registerSweepBenchmarks() {
  for (const bool fused : {false, true})
    for (std::int64_t n : kSweepSizes)
      for (std::int64_t threads : {1, 2})
        benchmark::RegisterBenchmark(
            ((fused ? "sweep_fused/N:" : "sweep/N:") + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
            sweepBenchmark, n, threads, fused)
            ->Iterations(iterationsFor(static_cast<double>(n), 1.0, 10))
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
