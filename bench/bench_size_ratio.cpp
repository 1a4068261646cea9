// The size target's ratio (issue 3: the cost per particle-step at 1M within
// 15 % of 15k), timed in pairs. Each iteration times a run of steps of the
// race's 15k packing, one step of a large sweep packing (after an untimed
// one: a large run's steady state) and another run of 15k steps (after
// kSmallSettleSteps untimed ones, below), each 15k run about half the large
// step's particle-steps, and takes the ratio of the large step's cost per
// particle-step to the 15k runs'; `ratio` is the median of those ratios
// (large over 15k: the target asks for 1.15 or less). An iteration in which
// either system updated its lists during a timed span is left out (`used`
// counts the others): the small one runs many times as many steps, and
// would take nearly all the refreshes.
//
// Why in pairs: on these shared VMs the same step's cost drifts by up to a
// factor of two within minutes (docs/performance.md), far more than the 15 %
// the target allows, so sizes timed in different benchmarks, seconds or
// minutes apart, are not comparable; timed within the same tenth of a second
// they are. Both systems step as `step` and `sweep` do (System::step, the
// default schedule and order); the large packing is tiled from the 30k one.
#include <algorithm>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"

namespace dem::bench {
namespace {

// Untimed 15k steps between the large step and the 15k run after it, so
// that the run times the 15k step's steady cost: on 2 threads the 15k step
// took 20-30 steps to come back to it after a 1M step (30 ns a particle-step,
// then 26, 25, ..., 17.3 from about the 24th on), on 1 thread 2-10. After one
// untimed step, as before, the 15k runs read 19.2 ns in the 1M pairs and 21.8
// in the 128k ones against 17.9 for the steady step (docs/performance.md,
// "The 15k runs' settling"). The run before the large step follows the last
// iteration's run after it, settled.
constexpr int kSmallSettleSteps = 32;

void sizeRatioBenchmark(benchmark::State& state, std::int64_t large, std::int64_t threads) {
  useThreads(threads);
  System small = warmedUpSystem(benchPacking(15000), 0);
  System big = warmedUpSystem(sweepPacking(large), 0);
  const double n_small = static_cast<double>(small.particles().size());
  const double n_big = static_cast<double>(big.particles().size());
  const int small_steps = std::max(1, static_cast<int>(n_big / n_small / 2.0));
  const auto smallRun = [&] {
    for (int k = 0; k < small_steps; ++k) small.step();
  };
  // The lists' updates so far, of both systems.
  const auto updates = [&] {
    return small.refreshCount() + small.rebuildCount() + big.refreshCount() + big.rebuildCount();
  };
  // Times body(); `clean` turns false if either system updated its lists meanwhile.
  bool clean = true;
  const auto timed = [&](auto&& body) {
    const std::uint64_t before = updates();
    const double s = secondsOf(body);
    clean = clean && updates() == before;
    return s;
  };
  std::vector<double> ratios, small_ns, big_ns;  // ns per particle-step
  const auto settleSmall = [&] {
    for (int k = 0; k < kSmallSettleSteps; ++k) small.step();
  };
  settleSmall();  // untimed (later iterations' first runs follow the last ones')
  for (auto _ : state) {
    clean = true;
    const double before = timed(smallRun);
    big.step();
    const double big_s = timed([&] { big.step(); });
    settleSmall();
    const double after = timed(smallRun);
    if (!clean) continue;
    small_ns.push_back(1e9 * (before + after) / (2.0 * small_steps * n_small));
    big_ns.push_back(1e9 * big_s / n_big);
    ratios.push_back(big_ns.back() / small_ns.back());
  }
  if (ratios.empty()) {
    state.SkipWithError("every iteration updated the lists during a timed span");
    return;
  }
  state.counters["ratio"] = median(ratios);
  state.counters["ratio_min"] = *std::min_element(ratios.begin(), ratios.end());
  state.counters["ratio_max"] = *std::max_element(ratios.begin(), ratios.end());
  // Medians each on its own: their quotient is not `ratio`.
  state.counters["ns_15k"] = median(small_ns);
  state.counters["ns_large"] = median(big_ns);
  state.counters["used"] = static_cast<double>(ratios.size());
  state.counters["particles"] = n_big;
  // Force-list pairs a particle, of each packing at the end.
  state.counters["pairs_15k"] = static_cast<double>(small.pairs().size()) / n_small;
  state.counters["pairs_large"] = static_cast<double>(big.pairs().size()) / n_big;
}

}  // namespace

void registerSizeRatioBenchmarks() {
  for (std::int64_t n : {128000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("size_ratio/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   sizeRatioBenchmark, n, threads)
          ->Iterations(iterationsFor(2.0 * static_cast<double>(n), 1.0, 25))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
