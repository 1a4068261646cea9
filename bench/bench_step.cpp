// The full time step of the race configuration, as `dem bench` times it (the
// default schedule: fused at these sizes); step_two_passes the same steps as
// two passes over all particles. The counter pairs_across_middle counts the
// force-list pairs whose members lie on either side of the middle block
// boundary: what two threads exchange between their cores at every step.
#include <string>

#include "bench_registry.h"
#include "bench_support.h"

namespace dem::bench {
namespace {

std::size_t pairsAcrossMiddle(const System& system) {
  const PairList& pairs = system.pairs();
  const auto cut = static_cast<std::int32_t>(blockCount(system.particles().size()) / 2 * kBlockSize);
  std::size_t across = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) across += pairs.first[k] < cut && pairs.second[k] >= cut;
  return across;
}

void stepBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads, bool two_passes) {
  useThreads(threads);
  System system = warmedUpSystem(benchPacking(n), 0);
  if (two_passes) system.setStepSchedule(System::StepSchedule::TwoPasses);
  const double loop_s = timedLoop(state, [&] { system.step(); });
  setParticleCounters(state, system.particles().size(), loop_s);
  setListCounters(state, system);
  state.counters["pairs"] = static_cast<double>(system.pairs().size());
  state.counters["pairs_across_middle"] = static_cast<double>(pairsAcrossMiddle(system));
}

}  // namespace

void registerStepBenchmarks() {
  for (const bool two_passes : {false, true})
    for (std::int64_t n : {15000, 30000})
      for (std::int64_t threads : {1, 2})
        benchmark::RegisterBenchmark(
            ((two_passes ? "step_two_passes/N:" : "step/N:") + std::to_string(n) + "/omp:" + std::to_string(threads))
                .c_str(),
            stepBenchmark, n, threads, two_passes)
            ->Iterations(iterationsFor(static_cast<double>(n)))
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
