// Full steps from 2k to 1M spheres, on packings tiled from the 30k one: where
// the step stops fitting in cache, and how two threads scale with size.
// `sweep` runs the step as a case would (System::StepSchedule::Automatic:
// fused from kFusedStepFromParticles on, and on one thread at every size);
// sweep_two_passes and sweep_fused force one schedule at every size, to show
// what fusing saves where; sweep_layered steps in the layered order
// (SystemParams::layered_cells), and sweep_run runs the steps in it as
// System::run does, in waves where it may.
#include <algorithm>
#include <string>

#include "bench_registry.h"
#include "bench_support.h"
#include "step_wave.h"

namespace dem::bench {
namespace {

void sweepBenchmark(benchmark::State& state, std::int64_t target, std::int64_t threads, System::StepSchedule schedule,
                    bool layered) {
  useThreads(threads);
  System system = warmedUpSystem(sweepPacking(target), 0);
  system.setStepSchedule(schedule);
  if (layered) {
    system.setLayeredCells(true);
    system.updateNeighbours();  // the sort, before the timed loop
  }
  const std::uint64_t alone_before = system.stepsOnOneThread();
  double first_s = 0.0;
  const double loop_s = timedLoop(
      state, [&] { system.step(); }, &first_s);
  setParticleCounters(state, system.particles().size(), loop_s);
  state.counters["first_step_ms"] = 1e3 * first_s;
  setListCounters(state, system);
  // How the team's steps ran; a small system's steps alone (System's team
  // choice) run fused whatever this says, and "alone" is their share (of
  // the timed steps and timedLoop's untimed first).
  state.counters["fused"] = system.fusedPasses() ? 1.0 : 0.0;
  state.counters["alone"] =
      static_cast<double>(system.stepsOnOneThread() - alone_before) / static_cast<double>(state.iterations() + 1);
}

// Steps as System::run takes them in the layered order
// (SystemParams::layered_cells): from kWavesFromParticles on a team of one,
// kWaveSteps at a time in one sweep (step_wave.h); an iteration is a wave.
void sweepRunBenchmark(benchmark::State& state, std::int64_t target, std::int64_t threads) {
  useThreads(threads);
  System system = warmedUpSystem(sweepPacking(target), 0);
  system.setLayeredCells(true);
  system.updateNeighbours();  // the sort, before the timed loop
  const std::uint64_t waves_before = system.waveCount();
  const double loop_s = timedLoop(state, [&] { system.run(kWaveSteps); });
  setParticleCounters(state, system.particles().size(), loop_s, kWaveSteps);
  setListCounters(state, system);
  state.counters["waves"] =  // a run's, timedLoop's untimed first included
      static_cast<double>(system.waveCount() - waves_before) / static_cast<double>(state.iterations() + 1);
  state.counters["updates_in_waves"] = static_cast<double>(system.updatesInWaves());
}

}  // namespace

void registerSweepBenchmarks() {
  for (std::int64_t n : kSweepSizes)
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("sweep_run/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   sweepRunBenchmark, n, threads)
          ->Iterations(std::max<std::int64_t>(5, iterationsFor(static_cast<double>(n), 1.0, 10) / kWaveSteps))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
  using Schedule = System::StepSchedule;
  struct Family {
    const char* name;
    Schedule schedule;
    bool layered;  // SystemParams::layered_cells
  };
  const Family families[] = {{"sweep", Schedule::Automatic, false},
                             {"sweep_two_passes", Schedule::TwoPasses, false},
                             {"sweep_fused", Schedule::Fused, false},
                             {"sweep_layered", Schedule::Automatic, true}};
  for (const Family& f : families)
    for (std::int64_t n : kSweepSizes)
      for (std::int64_t threads : {1, 2})
        benchmark::RegisterBenchmark(
            (std::string(f.name) + "/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
            sweepBenchmark, n, threads, f.schedule, f.layered)
            ->Iterations(iterationsFor(static_cast<double>(n), 1.0, 10))
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
