// What the fused step (fused_step.h) keeps between its calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "cut_lines.h"
#include "displacement_watch.h"
#include "forwarded_results.h"
#include "handed_results.h"
#include "parallel.h"
#include "result_rings.h"
#include "timed_choice.h"
#include "wall_contact_list.h"

namespace dem {

// Steps whose times the fused step's split sums before it moves the cut
// between the threads (BlockSplit). On a Zen 5 whose cores were 300-390 ns
// apart a round trip, a split learning from every step moved its cut back and
// forth about once in ten steps at 15k spheres, and each move cost the step
// after it 40-80 us (the moved particles' lines fetched from the other core,
// the handed slots found again); learning from 16 steps at a time it settles
// within a chunk or two of the balance (docs/performance.md, "The cut at
// whole chunks").
inline constexpr int kFusedSplitPeriod = 16;

// The fused step's loop (fused_step.h): its split of the particle chunks;
// each thread's runs of rows that reach a later thread's particles, and its
// handed results (handed_results.h), both kept while the force list and the
// thread's range stay; the forwarded far results (forwarded_results.h); each thread's signs that it has found its
// handed slots and handed over its results this call; the record lines of each thread's
// particles that earlier threads read (cut_lines.h); how far each thread's particles moved;
// the walls' totals summed on from thread to thread.
struct FusedLoop {
  struct Reaching {
    std::uint64_t list_serial = 0;                          // PairList::serial the runs were found in (0: none)
    std::size_t begin = 0, end = 0;                         // the thread's range searched; a row reaches past `end`
    std::vector<std::pair<std::size_t, std::size_t>> runs;  // [begin, end) rows
  };
  struct alignas(64) Done {  // a cache line each: threads poll the others'
    std::uint64_t call = 0;
  };
  BlockSplit split{kFusedSplitPeriod};  // of the chunks (parallel.h's kChunkSize)
  // Whether the fused step hands the results across its cut over
  // (handed_results.h). Which is faster depends on how far apart the cores are:
  // on a Zen 5 whose cores were 260-400 ns apart a round trip it took the race's
  // 15k step on 2 threads from 22.6 to 20.1 ns, while they were 57-72 ns apart
  // it made it 4 % slower. The bits are the same either way, so the step times
  // both now and then and keeps the faster, as the machine changes under it
  // (timed_choice.h). Its first way hands them over.
  TimedChoice hand_over;
  std::vector<Reaching> reaching;        // [thread]
  std::vector<HandedResults> handed;     // [thread]: the copies of earlier threads' slots it gathers
  std::vector<CutLines> cut_lines;       // [thread]: the record lines earlier threads read
  std::vector<Done> found;               // [thread]: the call for which its handed slots are found
  std::vector<Done> done;                // [thread]: the call whose reaching rows it has computed and handed over
  std::vector<PassDisplacement> travel;  // [thread]
  // The walls' totals summed on from thread to thread (fusedStep): thread t's
  // sums over the chunks up to its range's end, and the call for which it
  // has them; the last thread's are the call's totals.
  struct alignas(64) RunningWallSums {  // each thread writes only its own (the headers a line apart)
    std::vector<WallTotals> sums;
  };
  std::vector<RunningWallSums> wall_sums;  // [thread]
  std::vector<Done> walls_summed;          // [thread]
  std::size_t wall_totals_of = 0;          // the thread whose sums are the last call's totals
  std::uint64_t calls = 0;
  // The far results the pair pass forwards to their gather, for the list
  // they were found in, and where it does: beyond forward_beyond_particles
  // particles, the slots whose members lie more than forward_distance apart
  // (forwarded_results.h; a choice of speed, the bits are the same).
  ForwardedResults forwarded;
  std::size_t forward_beyond_particles = kForwardFarResultsBeyondParticles;
  std::size_t forward_distance = kForwardDistance;
  // Beyond this many particles the step's blocks hold kLargeBlockSize particles (parallel.h).
  std::size_t large_blocks_beyond_particles = kLargeBlocksBeyondParticles;
  // Where a step that need not keep its results keeps them (result_rings.h),
  // and whether the last call left them in the force list.
  ResultRings rings;
  bool results_in_list = true;

  void prepare(int threads) {
    const auto count = static_cast<std::size_t>(threads);
    split.prepare(threads);
    if (reaching.size() < count) reaching.resize(count);
    if (handed.size() < count) handed.resize(count);
    if (cut_lines.size() < count) cut_lines.resize(count);
    if (found.size() < count) found.resize(count);
    if (done.size() < count) done.resize(count);
    if (wall_sums.size() < count) wall_sums.resize(count);
    if (walls_summed.size() < count) walls_summed.resize(count);
    travel.assign(count, PassDisplacement{});
  }
  // The walls' totals of the last call: one per wall, summed over the chunks in order.
  const std::vector<WallTotals>& wallTotals() const { return wall_sums[wall_totals_of].sums; }
};

}  // namespace dem
