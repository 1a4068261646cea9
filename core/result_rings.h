// Where the fused step keeps this step's pair results when no one will read
// them after it: in a ring of slots per thread, reused from block to block,
// instead of in the force list's result array (PairList::result).
//
// Why: the pair pass writes each slot's result (48 bytes) and the gather
// reads it back a few blocks later. In the force list every result line is
// read for ownership and later written back, about 230 of the 750 bytes a
// particle-step moves at 1M particles; in a ring of 3 MiB the lines stay in
// cache from step to step. Timed in pairs on a Zen 5 (bench ring_ratio;
// docs/performance.md, "Pair results in rings"): the 1M and 512k steps
// 9-13 % faster on 1 and 2 threads.
//
// Why it is valid: slot k's result lies at ring[k % slots] until the pair
// pass writes slot k + slots. The fused step keeps its pair pass at most
// run_ahead_blocks blocks ahead of its gather (fused_step.h), so when
// particle j gathers, the newest slot written lies below
// row_start[j + reachRows()]; every slot j reads at least `slots` below
// that is forwarded instead (forwarded_results.h: a slot's results are then
// copied, as it is computed, into an array in the gather's order). A list
// with a row so long that j's own slots could be overwritten (more than
// `slots` slots in reachRows() rows) does not use the ring. Slots of
// earlier threads' rows (those rows reach this thread's particles, and each
// thread computes them first, fused_step.h) go to the force list, where the
// later thread reads them. The sums run in the same order from the same
// values: the same bits.
#pragma once

#include <cstddef>
#include <vector>

#include "aligned_vector.h"
#include "pair_list.h"
#include "parallel.h"

namespace dem {

// Slots in each thread's ring: a power of 2, 3 MiB. At 1M particles and the
// default forwarding distance, a ring of 65,536 slots forwards no more than
// the distance does alone; half of it was too short for that distance.
inline constexpr std::size_t kResultRingSlots = 65536;
// Blocks the fused step's pair pass may run ahead of its gather while a
// thread waits for the earlier threads' reaching rows.
inline constexpr std::size_t kRingRunAheadBlocks = 4;

struct ResultRings {
  std::size_t slots = kResultRingSlots;  // a power of 2
  std::size_t run_ahead_blocks = kRingRunAheadBlocks;
  // For tests: the pair pass runs as far ahead as it may before every
  // block's gather, not only while the thread waits, so that the rings'
  // bound is reached on any number of threads.
  bool always_run_ahead = false;
  std::size_t block_size = kBlockSize;          // the fused step's block, set by it
  std::vector<AlignedVector<PairResult>> ring;  // [thread]

  // Rows past a gathered particle that the pair pass may have computed.
  std::size_t reachRows() const { return run_ahead_blocks * block_size; }
  void prepare(int threads) {
    ring.resize(static_cast<std::size_t>(threads));
    for (AlignedVector<PairResult>& r : ring)
      if (r.size() != slots) r.assign(slots, PairResult{});
  }
  std::size_t mask() const { return slots - 1; }
  // Gives the rings' memory back (while the step keeps its results in the list).
  void release() { ring = {}; }
  std::size_t bytes() const {
    std::size_t sum = 0;
    for (const AlignedVector<PairResult>& r : ring) sum += bytesOf(r);
    return sum;
  }
};

}  // namespace dem
