// The step's two passes fused, block by block: a block's pair forces, then the
// motion of the block's particles while their slot results are still in cache.
// Beyond the L3 this saves the slot results' round trip through memory.
//
// Why it is valid: a pair's first member comes before its second. So once a
// thread has computed the rows of its blocks up to this one, every pair that
// touches this block's particles is computed, except pairs whose first member
// belongs to an earlier thread's range; and no later pair reads this block's
// records. Those cross pairs are computed first: each thread begins with the
// rows of its range that reach past its end (a row ascends in its second
// member, so its last slot tells), up to kHandedResultsUpToParticles hands the
// results of those pairs to the threads that gather them (handed_results.h),
// and then says so. A thread moves no particle before every earlier thread has
// said so; until then it computes the pairs of its next blocks, which read only
// its own particles. After that no thread reads another's particles, and each
// moves a block as soon as its rows are done (a later thread first computes a
// few blocks' rows more while it asks for the lines across its cut,
// cut_lines.h). At its end each thread adds its chunks' wall totals on to the
// earlier threads' sums.
//
// The bits are those of the two passes: every pair and every particle is
// computed by the same kernels, each particle's slots summed in the same
// order; only when each is computed changes. Beyond
// kForwardFarResultsBeyondParticles the results of far pairs are forwarded
// (forwarded_results.h), and a step whose results no one reads afterwards
// keeps them in rings (result_rings.h): where each is read from changes.
#pragma once

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cstdint>
#include <utility>
#include <vector>

#include "fused_loop.h"
#include "handed_results.h"
#include "pair_forces.h"
#include "parallel.h"
#include "particle_update.h"
#include "result_rings.h"

namespace dem {

namespace detail {

// Rows closer than this to each other go in one early run: computing a row
// early is always allowed, and fewer, longer runs keep the pair loops long.
// Each run, and each piece of a block's rows between runs, ends in a short
// chunk (pair_forces.h): with a gap of 4 rows the reaching rows of a 15k
// packing made so many that the pair loops took a fifth longer than in the
// two passes; with 64, an eighth of a block, the fused step there is as fast
// as the two passes (docs/performance.md).
inline constexpr std::size_t kEarlyRunGap = 64;

// The runs of rows in [begin, end) that reach a particle at or after `end`,
// with gaps of fewer than `gap` rows between them merged in.
inline void findReachingRows(const std::int32_t* row, const std::int32_t* second, std::size_t begin, std::size_t end,
                             std::vector<std::pair<std::size_t, std::size_t>>& runs, std::size_t gap = kEarlyRunGap) {
  runs.clear();
  const std::int32_t reach = static_cast<std::int32_t>(end);
  for (std::size_t i = begin; i < end; ++i) {
    const std::int32_t last = row[i + 1] - 1;
    if (last < row[i] || second[last] < reach) continue;
    if (!runs.empty() && i - runs.back().second < gap) {
      runs.back().second = i + 1;
    } else {
      runs.emplace_back(i, i + 1);
    }
  }
}

}  // namespace detail

// Up to this many particles the threads hand the results across their cut
// over (handed_results.h). On a Zen 5 whose cores were 290-390 ns apart the
// race's 15k and 30k and the sweep's 32k ran 4-10 % faster a step for it,
// 128k level, and 1M 3.5 % slower, its 26k handed results a buffer of 1.25 MB
// whose lines cost more than reading the slots where they lie.
inline constexpr std::size_t kHandedResultsUpToParticles = 65536;
// Once the earlier threads have computed their reaching rows, a later thread
// that gathers handed copies computes the pairs of this many blocks beyond
// those holding the particles they read before it moves any, while it asks
// for those particles' record lines and its handed copies (cut_lines.h), so
// that the lines are there when its first moves need them. It goes with the
// handing over, which the step times against not handing over (FusedLoop::
// hand_over) and keeps while the cores are far apart. On a Zen 5 whose cores
// were 275-400 ns apart, with the walls' totals summed by the threads either
// way, 4 blocks made the suite's 15k step on 2 threads 3.8-5.4 % faster and
// its 30k step between 1.7 % faster and 1.1 % slower, in two sets of
// alternating rounds; 2 blocks were slower, 6 no faster (docs/performance.md,
// "Lines across the cut asked for ahead").
inline constexpr std::size_t kCutRunAheadBlocks = 4;

// A step that forwards never hands over (fusedStep's may_hand_over); this
// only keeps the default sizes apart: up to 65,536 particles the threads
// hand over, beyond it the step forwards.
static_assert(kForwardFarResultsBeyondParticles >= kHandedResultsUpToParticles,
              "forwarding by default should begin where handing over ends");

// One step's forces and motion; returns how far the particles moved
// (PassDisplacement; the displacement since the force list's refresh only
// when `measure_displacement`). Without `keep_results` the step may leave
// its pair results in rings instead of the force list (result_rings.h);
// loop.results_in_list then says whether it did.
template <class Law>
PassDisplacement fusedStep(const Law& law, const MotionParams& motion, std::span<const Wall> walls, PairList& pairs,
                           WallContactList& wall_contacts, const BuildPositions& built_at, ParticleStore& p,
                           FusedLoop& loop, bool measure_displacement = true, bool keep_results = true) {
  const auto pv = detail::pairKernelView<Law::kHistorySize>(p, pairs);
  const detail::ParticleKernelView v = detail::particleKernelView(pairs, built_at, p, measure_displacement);
  const std::int32_t* row = pairs.row_start.data();
  const std::int32_t* second = pairs.second.data();
  const std::size_t n = p.size();
  // The threads' ranges are cut at whole chunks, finer than blocks: a block
  // of the race's 15k spheres was 7 % of a thread's step on 2 threads, so a
  // cut at blocks left the threads up to that far apart.
  const std::size_t chunks = chunkCount(n);
  // Blocks of the size's: the rings' reach below counts in them.
  const std::size_t block_size = fusedBlockSize(n, loop.large_blocks_beyond_particles);
  loop.rings.block_size = block_size;
  wall_contacts.prepareChunkTotals(chunks, walls.size());
  const int threads = omp_get_max_threads();
  loop.prepare(threads);
  const std::uint64_t call = ++loop.calls;
  // Far results forwarded beyond a size (forwarded_results.h), found again for each new list.
  const bool forward = n > loop.forward_beyond_particles;
  if (!forward) {
    if (loop.forwarded.list_serial != 0) loop.forwarded.release();
    if (!loop.rings.ring.empty()) loop.rings.release();
  } else if (!loop.forwarded.foundFor(pairs.serial, n, loop.forward_distance, loop.rings.slots,
                                      loop.rings.reachRows())) {
    loop.forwarded.find(pairs, n, loop.forward_distance, loop.rings.slots, loop.rings.reachRows());
  }
  const ForwardedEntries forwarded_entries = loop.forwarded.view();
  // The results in rings where no one reads them after the step and the list allows.
  const bool use_rings = forward && !keep_results && loop.forwarded.ring_fits;
  if (use_rings) loop.rings.prepare(threads);
  loop.results_in_list = !use_rings;
  // Handed over where the size allows and the last trial found it faster
  // (FusedLoop::hand_over); the copies are kept while not. Both read a
  // particle's first partner entries from copies: a step does one or the other.
  const bool may_hand_over = !forward && n <= kHandedResultsUpToParticles && threads > 1;
  const bool hand_over = may_hand_over && loop.hand_over.firstWay(call);
  const double call_start = omp_get_wtime();
  bool timed = true;
#pragma omp parallel
  {
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const double start = omp_get_wtime();
    double waited = 0.0;
    std::size_t first_chunk = 0, last_chunk = 0;
    loop.split.range(t, team, chunks, first_chunk, last_chunk);
    const std::size_t range_begin = std::min(n, first_chunk * kChunkSize);
    const std::size_t range_end = std::min(n, last_chunk * kChunkSize);
    // The range's blocks, counted from its beginning (the last one shorter).
    const std::size_t blocks = (range_end - range_begin + block_size - 1) / block_size;
    const auto blockBegin = [&](std::size_t b) { return range_begin + b * block_size; };
    const auto blockEnd = [&](std::size_t b) { return std::min(range_end, blockBegin(b) + block_size); };
    // The thread's results go to its ring, or to the force list.
    auto thread_pv = pv;
    if (use_rings)
      thread_pv.out = loop.rings.ring[static_cast<std::size_t>(t)].data(), thread_pv.out_mask = loop.rings.mask();
    const auto pairRowsInto = [&](const auto& view, std::size_t begin, std::size_t end) {
      if (begin >= end) return;
      detail::pairBlock(law, view, motion.dt, static_cast<std::size_t>(row[begin]), static_cast<std::size_t>(row[end]));
      // Copied while in cache; rows reaching a later thread's particles are
      // copied before the sign that they are done.
      if (forward) loop.forwarded.copyFrom(view.out, row[begin], row[end], view.out_mask);
    };
    const auto pairRows = [&](std::size_t begin, std::size_t end) { pairRowsInto(thread_pv, begin, end); };
    // The reaching rows' results went to the force list, where later threads
    // read them; the ring gets them when the block's other rows get theirs.
    const auto ringCopy = [&](std::size_t begin, std::size_t end) {
      if (!use_rings) return;
      for (std::int32_t k = row[begin]; k < row[end]; ++k)
        thread_pv.out[static_cast<std::size_t>(k) & thread_pv.out_mask] = pv.out[k];
    };

    // First the rows reaching a later thread's particles (the last thread has none).
    FusedLoop::Reaching& reaching = loop.reaching[static_cast<std::size_t>(t)];
    if (t + 1 == team) {
      reaching.runs.clear(), reaching.list_serial = 0;
    } else if (reaching.list_serial != pairs.serial || reaching.begin != range_begin || reaching.end != range_end) {
      detail::findReachingRows(row, second, range_begin, range_end, reaching.runs);
      reaching.list_serial = pairs.serial, reaching.begin = range_begin, reaching.end = range_end;
    }
    const auto& early = reaching.runs;
    const auto sign = [call](FusedLoop::Done& d) {
      std::atomic_ref<std::uint64_t>(d.call).store(call, std::memory_order_release);
    };
    const auto isSigned = [call](FusedLoop::Done& d) {
      return std::atomic_ref<std::uint64_t>(d.call).load(std::memory_order_acquire) == call;
    };
    // Which slots of earlier threads this thread's particles gather, kept
    // like the reaching rows (found while the earlier threads compute theirs).
    HandedResults& handed = loop.handed[static_cast<std::size_t>(t)];
    if (!may_hand_over) {
      if (handed.list_serial != 0) handed = HandedResults{};  // gives its memory back
    } else if (hand_over && t > 0 && !handed.foundFor(pairs.serial, range_begin, range_end)) {
      handed.find(pairs.slots(), pairs.serial, range_begin, range_end);
    }
    sign(loop.found[static_cast<std::size_t>(t)]);
    for (const auto& [begin, end] : early) pairRowsInto(pv, begin, end);
    // Their results to every later thread that gathers them, then the sign
    // that they and the reaching rows are done (a release: the copies are
    // seen before it).
    for (int u = t + 1; hand_over && u < team; ++u) {
      FusedLoop::Done& found = loop.found[static_cast<std::size_t>(u)];
      while (!isSigned(found)) __builtin_ia32_pause();
      loop.handed[static_cast<std::size_t>(u)].copyFrom(pv.out, row[range_begin], row[range_end]);
    }
    sign(loop.done[static_cast<std::size_t>(t)]);

    // Then block by block: a block's remaining rows, then its particles, which
    // wait (while later blocks' rows are computed) until every earlier thread
    // has computed its reaching rows.
    const auto earlierDone = [&] {
      for (int u = 0; u < t; ++u)
        if (!isSigned(loop.done[static_cast<std::size_t>(u)])) return false;
      return true;
    };
    // Spins until `ready()`, the time counted as waited (the split learns from work only).
    const auto waitUntil = [&](auto&& ready) {
      const double wait_start = omp_get_wtime();
      while (!ready()) __builtin_ia32_pause();
      waited += omp_get_wtime() - wait_start;
    };
    // The gather reads the handed copies, in turn, for the slots of earlier threads.
    detail::ParticleKernelView own_view = v;
    const PairResult* handed_next = handed.result.data();
    if (hand_over && t > 0) own_view.slots.handed_below = handed.below, own_view.slots.handed_next = &handed_next;
    if (forward) {
      // The segmented sum reads the copies (row by row it could not: the
      // same bits either way), and asks for no partner slot ahead, near or
      // far (as in the pairs that timed it, docs/performance.md).
      own_view.slots.forwarded = &forwarded_entries;
      own_view.segmented_slot_sums = true, own_view.partner_prefetch_entries = 0;
      if (use_rings) {
        own_view.slots.ring = thread_pv.out, own_view.slots.ring_mask = thread_pv.out_mask;
        // Near slots of earlier threads (in the list) lie within the forwarding distance.
        own_view.slots.list_slot_end = row[range_begin];
        own_view.slots.list_reader_end = t == 0 ? 0 : range_begin + std::min(n, loop.forward_distance);
      }
    }
    // The record lines earlier threads read, kept like the handed slots (found
    // after the sign that the handed slots are, for which earlier threads wait).
    CutLines& cut = loop.cut_lines[static_cast<std::size_t>(t)];
    if (hand_over && t > 0 && !cut.foundFor(pairs.serial, range_begin, range_end, block_size))
      cut.find(pairs.slots(), pairs.serial, range_begin, range_end, block_size);
    bool may_move = t == 0;
    PassDisplacement travel;
    auto next_early = early.begin();
    std::size_t pairs_next = 0, move_next = 0;
    // Once the thread may move: the pairs of its next blocks up to
    // cut_run_ahead_end, whose chunks ask for the lines across the cut.
    LinesAhead lines_ahead;
    std::size_t cut_run_ahead_end = 0;
    const auto askForCutLines = [&] {
      if (!hand_over || t == 0 || cut.blocks == 0) return;
      cut_run_ahead_end = std::min(blocks, std::max(pairs_next, cut.blocks) + kCutRunAheadBlocks);
      lines_ahead.record_line = cut.record_line.data();
      lines_ahead.record_line_end = lines_ahead.record_line + cut.record_line.size();
      lines_ahead.pos = v.pos, lines_ahead.vel = v.vel, lines_ahead.spin = v.spin;
      lines_ahead.copies = reinterpret_cast<const char*>(handed.result.data());
      lines_ahead.copy_bytes = handed.result.size() * sizeof(PairResult);
      const std::int32_t from = row[std::min(range_end, blockBegin(pairs_next))];
      const std::int32_t to = row[std::min(range_end, blockBegin(cut_run_ahead_end))];
      lines_ahead.spread(static_cast<std::size_t>(to - from) / detail::kPairChunk);
      thread_pv.lines_ahead = &lines_ahead;
    };
    while (move_next < blocks) {
      if (!may_move && earlierDone()) may_move = true, askForCutLines();
      // With rings the pair pass runs at most run_ahead_blocks ahead (result_rings.h).
      const bool may_run_ahead = (!may_move || loop.rings.always_run_ahead || pairs_next < cut_run_ahead_end) &&
                                 (!use_rings || pairs_next - move_next < loop.rings.run_ahead_blocks);
      if (pairs_next < blocks && (pairs_next == move_next || may_run_ahead)) {
        // The block's rows not computed early.
        const std::size_t begin = blockBegin(pairs_next), end = blockEnd(pairs_next);
        std::size_t from = begin;
        while (next_early != early.end() && next_early->first < end) {
          pairRows(from, std::max(from, next_early->first));
          ringCopy(std::max(from, next_early->first), std::max(from, std::min(end, next_early->second)));
          from = std::max(from, std::min(end, next_early->second));
          if (next_early->second > end) break;  // the run goes on into the next block
          ++next_early;
        }
        pairRows(from, end);
        ++pairs_next;
      } else if (may_move) {
        const std::size_t begin = blockBegin(move_next), end = blockEnd(move_next);
        travel = travel.larger(detail::particleBlock(law, motion, walls, wall_contacts, own_view, begin, end));
        ++move_next;
      } else {
        waitUntil(earlierDone);
        may_move = true;
        askForCutLines();
      }
    }
    // The walls' totals: this thread's chunks added on to the earlier
    // threads' sums. The chunks in order, as System::reduceWallForces adds
    // them, so the same bits; but each thread adds its own while they are in
    // its cache, and only the sums cross to the next thread. (Reading every
    // chunk's totals after the step took 3.5 us of the race's 30k step on 2
    // threads whose cores were far apart: docs/performance.md.)
    if (!walls.empty()) {
      std::vector<WallTotals>& sums = loop.wall_sums[static_cast<std::size_t>(t)].sums;
      if (sums.size() != walls.size()) sums.resize(walls.size());
      std::fill(sums.begin(), sums.end(), WallTotals{});
      if (t > 0) {
        FusedLoop::Done& earlier = loop.walls_summed[static_cast<std::size_t>(t - 1)];
        waitUntil([&] { return isSigned(earlier); });
        const std::vector<WallTotals>& before = loop.wall_sums[static_cast<std::size_t>(t - 1)].sums;
        std::copy(before.begin(), before.end(), sums.begin());
      }
      addChunkTotals(wall_contacts, walls.size(), first_chunk, last_chunk, sums.data());
      sign(loop.walls_summed[static_cast<std::size_t>(t)]);
    }
    if (t + 1 == team) loop.wall_totals_of = static_cast<std::size_t>(t);
    // A thread that gathered copies used every one of them.
    assert(!hand_over || t == 0 || handed_next == handed.result.data() + handed.result.size());
    loop.travel[static_cast<std::size_t>(t)] = travel;
    // The split learns from each thread's own work, not from its waits.
    if (team == threads) {
      loop.split.record(t, omp_get_wtime() - start - waited);
    } else if (t == 0) {
      timed = false;  // a smaller team than asked for (nested, or limited): no lesson
    }
  }
  if (threads > 1 && timed) {
    loop.split.rebalance(threads, chunks);
    if (may_hand_over) loop.hand_over.record(call, omp_get_wtime() - call_start);
  }
  PassDisplacement travel;
  for (const PassDisplacement& d : loop.travel) travel = travel.larger(d);
  return travel;
}

}  // namespace dem
