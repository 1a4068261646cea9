// The fused step with the results of far pairs forwarded to their gather
// (core/forwarded_results.h) against the same step without, timed in pairs:
// two systems on the same large sweep packing, one forwarding as by default,
// the other never, stepped in turn (without, with, with, without) in each
// iteration; `forwarding_ratio` is the median of the iterations' ratios of cost per
// particle-step, with over without (below 1: forwarding pays). Iterations in
// which a list was refreshed or searched during a timed span are left out
// (`used` counts the rest). In pairs for the reason of size_ratio: on these
// VMs a step's cost drifts by up to a factor of two within minutes.
#include <limits>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"
#include "forwarded_results.h"

namespace dem::bench {
namespace {

void forwardingRatioBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System without = warmedUpSystem(sweepPacking(n), 0);
  System with = warmedUpSystem(sweepPacking(n), 0);
  without.setFarResultsForwarding(std::numeric_limits<std::size_t>::max(), kForwardDistance);
  const double particles = static_cast<double>(with.particles().size());
  const auto updates = [&] {
    return without.refreshCount() + without.rebuildCount() + with.refreshCount() + with.rebuildCount();
  };
  std::vector<double> ratios, ns_without, ns_with;
  without.step(), with.step();  // untimed: a list's first step finds what it forwards
  for (auto _ : state) {
    const std::uint64_t before = updates();
    const double a = secondsOf([&] { without.step(); });
    const double b = secondsOf([&] { with.step(); }) + secondsOf([&] { with.step(); });
    const double a2 = secondsOf([&] { without.step(); });
    if (updates() != before) continue;
    ns_without.push_back(1e9 * (a + a2) / (2.0 * particles));
    ns_with.push_back(1e9 * b / (2.0 * particles));
    ratios.push_back(ns_with.back() / ns_without.back());
  }
  if (ratios.empty()) {
    state.SkipWithError("every iteration updated the lists during a timed span");
    return;
  }
  state.counters["forwarding_ratio"] = median(ratios);
  state.counters["ns_without"] = median(ns_without);
  state.counters["ns_with"] = median(ns_with);
  state.counters["used"] = static_cast<double>(ratios.size());
  state.counters["particles"] = particles;
  // What forwarding costs besides: its memory, and finding the entries again
  // (at every new force list), timed here on its own.
  for (const MemoryPart& part : with.memoryBreakdown())
    if (part.what == "forwarded_results")
      state.counters["bytes_per_particle"] = static_cast<double>(part.bytes) / particles;
  ForwardedResults found;
  std::vector<double> finds;
  for (int k = 0; k < 5; ++k)
    finds.push_back(secondsOf([&] { found.find(with.pairs(), with.particles().size(), kForwardDistance); }));
  state.counters["find_ms"] = 1e3 * median(finds);
  state.counters["forwarded_share"] =
      static_cast<double>(found.owner.size()) / static_cast<double>(with.pairs().partner_slot.size());
}

}  // namespace

void registerForwardingBenchmarks() {
  for (std::int64_t n : {128000, 512000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(
          ("forwarding_ratio/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
          forwardingRatioBenchmark, n, threads)
          ->Iterations(iterationsFor(4.0 * static_cast<double>(n), 1.0, 40))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
