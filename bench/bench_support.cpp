#include "bench_support.h"

#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>

#include "bench_case.h"
#include "tiled_packing.h"

#ifndef DEM_BENCH_PACKINGS
#define DEM_BENCH_PACKINGS "bench/packings"
#endif

namespace dem::bench {

std::string packingsFolder() {
  const char* dir = std::getenv("DEM_PACKINGS");
  return dir ? dir : DEM_BENCH_PACKINGS;
}

std::string packingPath(std::int64_t n) { return packingsFolder() + "/packing_" + std::to_string(n) + ".txt"; }

const Packing& benchPacking(std::int64_t n) {
  static std::mutex mutex;
  static std::map<std::int64_t, std::unique_ptr<Packing>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[n];
  if (!slot) slot = std::make_unique<Packing>(readPackingFile(packingPath(n)));
  return *slot;
}

const Packing& sweepPacking(std::int64_t n) {
  static std::mutex mutex;
  static std::map<std::int64_t, std::unique_ptr<Packing>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[n];
  if (!slot) slot = std::make_unique<Packing>(tiledPacking(benchPacking(30000), static_cast<std::size_t>(n)));
  return *slot;
}

void useThreads(std::int64_t threads) { omp_set_num_threads(static_cast<int>(threads)); }

System warmedUpSystem(const Packing& packing, int warmup_steps) {
  System system = makeBenchSystem(packing);
  system.setPairForcesKept(System::PairForces::WhenAsked);
  system.run(static_cast<std::uint64_t>(warmup_steps));
  return system;
}

PairedSteps stepInPairs(benchmark::State& state, System& a, System& b) {
  const auto updates = [&] { return a.refreshCount() + a.rebuildCount() + b.refreshCount() + b.rebuildCount(); };
  const double na = static_cast<double>(a.particles().size()), nb = static_cast<double>(b.particles().size());
  PairedSteps out;
  a.step(), b.step();  // untimed: a list's first step finds what it forwards
  for (auto _ : state) {
    const std::uint64_t before = updates();
    const double a1 = secondsOf([&] { a.step(); });
    const double b2 = secondsOf([&] { b.step(); }) + secondsOf([&] { b.step(); });
    const double a2 = secondsOf([&] { a.step(); });
    if (updates() != before) continue;
    out.ns_a.push_back(1e9 * (a1 + a2) / (2.0 * na));
    out.ns_b.push_back(1e9 * b2 / (2.0 * nb));
    out.ratio.push_back(out.ns_b.back() / out.ns_a.back());
  }
  return out;
}

bool setPairedCounters(benchmark::State& state, const PairedSteps& paired, double particles, const char* ratio_name,
                       const char* ns_a, const char* ns_b) {
  if (paired.ratio.empty()) {
    state.SkipWithError("every iteration updated the lists during a timed span");
    return false;
  }
  state.counters[ratio_name] = median(paired.ratio);
  state.counters[ns_a] = median(paired.ns_a);
  state.counters[ns_b] = median(paired.ns_b);
  state.counters["used"] = static_cast<double>(paired.ratio.size());
  state.counters["particles"] = particles;
  return true;
}

void setParticleCounters(benchmark::State& state, std::size_t particles, double loop_s,
                         std::int64_t steps_per_iteration) {
  const double particle_steps = static_cast<double>(particles) * static_cast<double>(state.iterations()) *
                                static_cast<double>(steps_per_iteration);
  state.counters["particles"] = static_cast<double>(particles);
  state.counters["particle_steps_per_s"] = benchmark::Counter(particle_steps, benchmark::Counter::kIsRate);
  state.counters["ns_per_particle_step"] = particle_steps > 0.0 ? 1e9 * loop_s / particle_steps : 0.0;
}

void setListCounters(benchmark::State& state, const System& system) {
  state.counters["rebuilds"] = static_cast<double>(system.rebuildCount() - 1);
  state.counters["refreshes"] = static_cast<double>(system.refreshCount());
  state.counters["measures_per_step"] = static_cast<double>(system.displacementMeasures()) /
                                        static_cast<double>(std::max<std::uint64_t>(1, system.stepCount()));
}

}  // namespace dem::bench
