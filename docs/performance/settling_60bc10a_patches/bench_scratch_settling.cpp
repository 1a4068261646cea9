// SCRATCH: the 15k step's cost, step by step, after a step of a large system
// (as size_ratio times it): t<k> = median over iterations of the k-th small
// step's ns per particle-step after the large step (k = 0 is size_ratio's
// untimed one).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"
#include "parallel.h"

namespace dem::bench {
namespace {

void abBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System small = warmedUpSystem(benchPacking(15000), 0);
  System big = warmedUpSystem(sweepPacking(n), 0);
  small.step(), big.step();
  constexpr int kSteps = 48;
  std::vector<std::vector<double>> at(kSteps);
  const double ns = static_cast<double>(small.particles().size());
  const char* spec = std::getenv("DEM_AB_V");
  const int variant = spec ? std::atoi(spec) : 0;
  std::vector<char> junk(512u << 20, 1);
  if (variant == 4) {
    for (int k = 0; k < 400; ++k) small.step();  // learn a split, then keep it
    scratch_freeze_split = 1;
  }
  for (auto _ : state) {
    if (variant == 0 || variant == 4) big.step();
    if (variant == 1) {
      for (std::size_t i = 0; i < junk.size(); i += 64) junk[i] = static_cast<char>(junk[i] + 1);
    }
    if (variant == 3) {
      const ScopedTeam one(1);
      big.step();
    }
    for (int k = 0; k < kSteps; ++k) at[k].push_back(1e9 * secondsOf([&] { small.step(); }) / ns);
  }
  scratch_freeze_split = 0;
  for (int k = 0; k < kSteps; ++k) state.counters["t" + std::to_string(100 + k).substr(1)] = median(at[k]);
  // The large system's steps, one by one, after a run of 48 small ones.
  std::vector<std::vector<double>> big_at(6);
  const double nb = static_cast<double>(big.particles().size());
  for (int it = 0; it < 8; ++it) {
    for (int k = 0; k < kSteps; ++k) small.step();
    for (int k = 0; k < 6; ++k) big_at[k].push_back(1e9 * secondsOf([&] { big.step(); }) / nb);
  }
  for (int k = 0; k < 6; ++k) state.counters["b" + std::to_string(k)] = median(big_at[k]);
}

}  // namespace

void registerScratchAbBenchmarks() {
  for (std::int64_t n : {128000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("ab_scratch/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   abBenchmark, n, threads)
          ->Iterations(30)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
