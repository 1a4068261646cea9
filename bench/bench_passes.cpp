// The passes of a step, one at a time, on a packing that has been running for
// a few steps: neighbour rebuild, pair forces, the per-particle pass with and
// without its wall contacts (the difference is what the walls cost); the
// pair and particle passes also over the size sweep's packings, to show which
// pass leaves the cache first.
#include <string>
#include <variant>

#include "bench_registry.h"
#include "bench_support.h"
#include "pair_forces.h"
#include "particle_update.h"

namespace dem::bench {
namespace {

constexpr int kWarmupSteps = 10;

// Share of listed pairs whose members lie more than `distance` particles apart in
// storage order: their second member's record is far from the first's, so at large
// N it comes from memory rather than from the cache the first member's row warmed.
double farPairShare(const PairList& pairs, std::int32_t distance) {
  std::size_t far = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) far += pairs.second[k] - pairs.first[k] > distance;
  return pairs.size() > 0 ? static_cast<double>(far) / static_cast<double>(pairs.size()) : 0.0;
}

void rebuildBenchmark(benchmark::State& state, const Packing& packing, std::int64_t threads) {
  useThreads(threads);
  System system = warmedUpSystem(packing, kWarmupSteps);
  const double loop_s = timedLoop(state, [&] {
    system.invalidateNeighbours();
    system.updateNeighbours();
  });
  setParticleCounters(state, system.particles().size(), loop_s);
  state.counters["candidates"] = static_cast<double>(system.candidates().size());
  state.counters["pairs"] = static_cast<double>(system.pairs().size());
}

void pairPassBenchmark(benchmark::State& state, const Packing& packing, std::int64_t threads) {
  useThreads(threads);
  System system = warmedUpSystem(packing, kWarmupSteps);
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
  state.counters["far_pairs_4k"] = farPairShare(system.pairs(), 4096);
  state.counters["far_pairs_32k"] = farPairShare(system.pairs(), 32768);
}

// The particle pass moves particles under frozen pair forces; over the few
// thousand passes timed they drift by much less than a radius, which changes
// what is computed but not how much.
void particlePassBenchmark(benchmark::State& state, const Packing& packing, std::int64_t threads, bool with_walls) {
  useThreads(threads);
  System system = warmedUpSystem(packing, kWarmupSteps);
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
          // Measuring the displacement, as a step does when it may near the lists' limits.
          const PassDisplacement d =
              updateParticles(law, motion, system.walls(), system.pairs(), wall_contacts, built_at, p, true);
          benchmark::DoNotOptimize(d);
        });
      },
      system.law());
  setParticleCounters(state, p.size(), loop_s);
  state.counters["wall_contacts"] = static_cast<double>(wall_contacts.size());
}

using PassBenchmark = void (*)(benchmark::State&, const Packing&, std::int64_t);

// One benchmark per size and thread count; packing_of(n) gives the packing of size n.
template <class Sizes>
void registerFamily(const std::string& name, double cost_in_steps, PassBenchmark fn, const Sizes& sizes,
                    const Packing& (*packing_of)(std::int64_t)) {
  for (std::int64_t n : sizes)
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark((name + "/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   [fn, n, threads, packing_of](benchmark::State& s) { fn(s, packing_of(n), threads); })
          ->Iterations(iterationsFor(static_cast<double>(n), cost_in_steps, 10))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

void particlePassWithWalls(benchmark::State& s, const Packing& p, std::int64_t t) {
  particlePassBenchmark(s, p, t, true);
}
void particlePassNoWalls(benchmark::State& s, const Packing& p, std::int64_t t) {
  particlePassBenchmark(s, p, t, false);
}

}  // namespace

void registerPassBenchmarks() {
  // Cost guesses relative to a full step, to keep each run near the budget.
  constexpr std::int64_t kRaceSizes[] = {15000, 30000};
  registerFamily("rebuild", 10.0, rebuildBenchmark, kRaceSizes, benchPacking);
  registerFamily("pair_pass", 0.7, pairPassBenchmark, kRaceSizes, benchPacking);
  registerFamily("particle_pass", 0.3, particlePassWithWalls, kRaceSizes, benchPacking);
  registerFamily("particle_pass_no_walls", 0.3, particlePassNoWalls, kRaceSizes, benchPacking);
  registerFamily("sweep_pair_pass", 0.7, pairPassBenchmark, kSweepSizes, sweepPacking);
  registerFamily("sweep_particle_pass", 0.3, particlePassWithWalls, kSweepSizes, sweepPacking);
}

}  // namespace dem::bench
