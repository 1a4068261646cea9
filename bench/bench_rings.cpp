// The fused step keeping its pair results in rings of slots (core/result_rings.h)
// against the same step keeping them in the force list, timed in pairs: two
// systems on the same large sweep packing, both forwarding far results (as
// beyond 65,536 particles by default), one keeping its pair forces at every
// step, the other only when asked (never here), stepped in turn (list, rings,
// rings, list) in each iteration; `ring_ratio` is the median of the
// iterations' ratios of cost per particle-step, rings over list (below 1:
// the rings pay). Iterations in which a list was refreshed or searched during
// a timed span are left out (`used` counts the rest).
#include <string>

#include "bench_registry.h"
#include "bench_support.h"
#include "forwarded_results.h"
#include "result_rings.h"

namespace dem::bench {
namespace {

void ringRatioBenchmark(benchmark::State& state, std::int64_t n, std::int64_t threads) {
  useThreads(threads);
  System list = warmedUpSystem(sweepPacking(n), 0);
  System rings = warmedUpSystem(sweepPacking(n), 0);
  list.setPairForcesKept(System::PairForces::EveryStep);
  const double particles = static_cast<double>(rings.particles().size());
  const PairedSteps paired = stepInPairs(state, list, rings);
  if (!setPairedCounters(state, paired, particles, "ring_ratio", "ns_list", "ns_rings")) return;
  // 1 when the last step left its results in the rings (a list whose rows
  // outgrow the ring keeps them in the list).
  state.counters["in_rings"] = rings.pairForcesCurrent() ? 0.0 : 1.0;
  for (const MemoryPart& part : rings.memoryBreakdown())
    if (part.what == "result_rings") state.counters["bytes_per_particle"] = static_cast<double>(part.bytes) / particles;
  // The share of partner entries forwarded with the rings' bound, and by the distance alone.
  const std::size_t count = rings.particles().size();
  const double entries = static_cast<double>(rings.pairs().partner_slot.size());
  ForwardedResults found;
  found.find(rings.pairs(), count, kForwardDistance, kResultRingSlots, kRingRunAheadBlocks * fusedBlockSize(count));
  state.counters["forwarded_share"] = static_cast<double>(found.owner.size()) / entries;
  found.find(rings.pairs(), count, kForwardDistance);
  state.counters["forwarded_share_by_distance"] = static_cast<double>(found.owner.size()) / entries;
}

}  // namespace

void registerRingBenchmarks() {
  for (std::int64_t n : {128000, 512000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("ring_ratio/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   ringRatioBenchmark, n, threads)
          ->Iterations(iterationsFor(4.0 * static_cast<double>(n), 1.0, 40))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
