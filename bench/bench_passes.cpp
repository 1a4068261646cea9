// The passes of a step, one at a time, on a packing that has been running for
// a few steps: neighbour rebuild, pair forces, the per-particle pass with and
// without its wall contacts (the difference is what the walls cost).
#include <string>
#include <variant>

#include "bench_registry.h"
#include "bench_support.h"
#include "pair_forces.h"
#include "particle_update.h"

namespace dem::bench {
namespace {

constexpr int kWarmupSteps = 10;

void rebuildBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System system = warmedUpSystem(benchPacking(n), kWarmupSteps);
  const double loop_s = timedLoop(state, [&] {
    system.invalidateNeighbours();
    system.updateNeighbours();
  });
  setParticleCounters(state, system.particles().size(), loop_s);
  state.counters["candidates"] = static_cast<double>(system.candidates().size());
  state.counters["pairs"] = static_cast<double>(system.pairs().size());
}

void pairPassBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System system = warmedUpSystem(benchPacking(n), kWarmupSteps);
  const double dt = system.timeStep();
  const double loop_s = std::visit(
      [&](const auto& law) {
        return timedLoop(state, [&] { computePairForces(law, system.particles(), system.mutablePairs(), dt); });
      },
      system.law());
  setParticleCounters(state, system.particles().size(), loop_s);
  const double pair_evaluations = static_cast<double>(system.pairs().size()) * static_cast<double>(state.iterations());
  state.counters["candidates"] = static_cast<double>(system.candidates().size());
  state.counters["pairs"] = static_cast<double>(system.pairs().size());  // the force list, what is evaluated
  state.counters["ns_per_pair"] = pair_evaluations > 0.0 ? 1e9 * loop_s / pair_evaluations : 0.0;
}

// The particle pass moves particles under frozen pair forces; over the few
// thousand passes timed they drift by much less than a radius, which changes
// what is computed but not how much.
void particlePassBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads, bool with_walls) {
  useThreads(threads);
  System system = warmedUpSystem(benchPacking(n), kWarmupSteps);
  ParticleStore& p = system.particles();
  MotionParams motion;
  motion.dt = system.timeStep();
  BuildPositions built_at;
  built_at.reset(p);
  WallContactList no_walls;
  no_walls.row_start.assign(p.size() + 1, 0);
  WallContactList& wall_contacts = with_walls ? system.mutableWallContacts() : no_walls;
  const double loop_s = std::visit(
      [&](const auto& law) {
        return timedLoop(state, [&] {
          const double d2 = updateParticles(law, motion, system.walls(), system.pairs(), wall_contacts, built_at, p);
          benchmark::DoNotOptimize(d2);
        });
      },
      system.law());
  setParticleCounters(state, p.size(), loop_s);
  state.counters["wall_contacts"] = static_cast<double>(wall_contacts.size());
}

void registerFamily(const std::string& name, double cost_in_steps,
                    void (*fn)(benchmark::State&, std::int64_t, std::int64_t)) {
  for (std::int64_t n : {15000, 30000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark((name + "/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(), fn,
                                   n, threads)
          ->Iterations(iterationsFor(static_cast<double>(n), cost_in_steps))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace

void registerPassBenchmarks() {
  // Cost guesses relative to a full step, to keep each run near the budget.
  registerFamily("rebuild", 10.0, rebuildBenchmark);
  registerFamily("pair_pass", 0.7, pairPassBenchmark);
  registerFamily("particle_pass", 0.3,
                 [](benchmark::State& s, std::int64_t n, std::int64_t t) { particlePassBenchmark(s, n, t, true); });
  registerFamily("particle_pass_no_walls", 0.3,
                 [](benchmark::State& s, std::int64_t n, std::int64_t t) { particlePassBenchmark(s, n, t, false); });
}

}  // namespace dem::bench
