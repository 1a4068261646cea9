// The size target's ratio (issue 3: the cost per particle-step at 1M within
// 15 % of 15k), timed in pairs. Each iteration times one step of a large
// sweep packing between two runs of steps of the race's 15k packing, each
// run about half as many particle-steps, and takes the ratio of the two
// costs per particle-step; `ratio` is the median of those ratios.
//
// Why in pairs: on these shared VMs the same step's cost drifts by up to a
// factor of two within minutes (docs/performance.md), far more than the 15 %
// the target allows, so sizes timed in different benchmarks, seconds or
// minutes apart, are not comparable; timed within the same tenth of a second
// they are. Both systems step as `step` and `sweep` do (System::step, the
// default schedule and order).
#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"

namespace dem::bench {
namespace {

template <class Body>
double secondsOf(Body&& body) {
  const auto t0 = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

void sizeRatioBenchmark(benchmark::State& state, std::int64_t large, std::int64_t threads) {
  useThreads(threads);
  System small = warmedUpSystem(benchPacking(15000), 0);
  System big = warmedUpSystem(sweepPacking(large), 0);
  const double n_small = static_cast<double>(small.particles().size());
  const double n_big = static_cast<double>(big.particles().size());
  const int small_steps = std::max(1, static_cast<int>(n_big / n_small / 2.0));
  // A step untimed first: the large step has pushed the small packing out
  // of the caches, which its first step would pay for (about 5 MB, a sizable
  // share of a 15k step's time).
  const auto smallRun = [&] {
    for (int k = 0; k < small_steps; ++k) small.step();
  };
  const auto warmSmall = [&] { small.step(); };
  std::vector<double> ratios, small_ns, big_ns;  // ns per particle-step
  for (auto _ : state) {
    warmSmall();
    const double before = secondsOf(smallRun);
    const double big_s = secondsOf([&] { big.step(); });
    warmSmall();
    const double after = secondsOf(smallRun);
    small_ns.push_back(1e9 * (before + after) / (2.0 * small_steps * n_small));
    big_ns.push_back(1e9 * big_s / n_big);
    ratios.push_back(big_ns.back() / small_ns.back());
  }
  state.counters["ratio"] = median(ratios);
  state.counters["ratio_min"] = *std::min_element(ratios.begin(), ratios.end());
  state.counters["ratio_max"] = *std::max_element(ratios.begin(), ratios.end());
  state.counters["ns_15k"] = median(small_ns);
  state.counters["ns_large"] = median(big_ns);
  state.counters["particles"] = n_big;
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
