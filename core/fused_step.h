// The step's two passes fused, block by block: a block's pair forces, then the
// motion of the block's particles while their slot results are still in cache.
// Beyond the L3 this saves the slot results' round trip through memory.
//
// Why it is valid: a pair's first member comes before its second. So once a
// thread has computed the rows of its blocks up to this one, every pair that
// touches this block's particles is computed, unless its first member belongs
// to an earlier thread's range; and no later pair reads this block's records.
// A particle with a partner in an earlier thread's range (along the split, and
// the few far pairs) is held back: the earlier thread may still be reading its
// records. Each thread moves its held-back particles after one barrier.
//
// The bits are those of the two passes: every pair and every particle is
// computed by the same kernels, each particle's slots summed in the same
// order; only when each is computed changes.
#pragma once

#include <omp.h>

#include <algorithm>
#include <cstdint>

#include "pair_forces.h"
#include "parallel.h"
#include "particle_update.h"

namespace dem {

namespace detail {

// Whether particle i has a partner before `range_begin`: its partner slots
// ascend, and slots ascend with their first member, so the first is the lowest.
inline bool hasPartnerBefore(const SlotView& s, std::size_t i, std::size_t range_begin) {
  const std::int32_t q = s.partner_start[i];
  return q < s.partner_start[i + 1] && static_cast<std::size_t>(s.first[s.partner_slot[q]]) < range_begin;
}

}  // namespace detail

// One step's forces and motion; returns the largest squared displacement since
// the last build, m^2.
template <class Law>
double fusedStep(const Law& law, const MotionParams& motion, std::span<const Wall> walls, PairList& pairs,
                 WallContactList& wall_contacts, const BuildPositions& built_at, ParticleStore& p, FusedLoop& loop) {
  const auto pv = detail::pairKernelView<Law::kHistorySize>(p, pairs);
  const detail::ParticleKernelView v = detail::particleKernelView(pairs, built_at, p);
  const std::int32_t* row = pairs.row_start.data();
  const std::size_t n = p.size();
  const std::size_t blocks = blockCount(n);
  const int threads = omp_get_max_threads();
  loop.split.prepare(threads);
  if (static_cast<int>(loop.held_back.size()) < threads) loop.held_back.resize(static_cast<std::size_t>(threads));
  loop.max_d2.assign(static_cast<std::size_t>(threads), 0.0);
  bool timed = true;
#pragma omp parallel
  {
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const double start = omp_get_wtime();
    std::size_t first_block = 0, last_block = 0;
    loop.split.range(t, team, blocks, first_block, last_block);
    const std::size_t range_begin = first_block * kBlockSize;
    auto& held = loop.held_back[static_cast<std::size_t>(t)];
    held.clear();
    double max_d2 = 0.0;
    const auto move = [&](std::size_t begin, std::size_t end) {
      if (begin < end)
        max_d2 = std::max(max_d2, detail::particleBlock(law, motion, walls, wall_contacts, v, begin, end));
    };
    for (std::size_t b = first_block; b < last_block; ++b) {
      const std::size_t begin = b * kBlockSize, end = std::min(n, begin + kBlockSize);
      detail::pairBlock(law, pv, motion.dt, static_cast<std::size_t>(row[begin]), static_cast<std::size_t>(row[end]));
      // The block's particles in runs: those free to move now, and those held back.
      std::size_t run = begin;
      for (std::size_t i = begin; i < end; ++i) {
        if (!detail::hasPartnerBefore(v.slots, i, range_begin)) continue;
        move(run, i);
        if (!held.empty() && held.back().second == i) {
          ++held.back().second;
        } else {
          held.emplace_back(i, i + 1);
        }
        run = i + 1;
      }
      move(run, end);
    }
    // The split learns from each thread's own work, not from its wait at the barrier.
    const double own_first_phase = omp_get_wtime() - start;
#pragma omp barrier
    const double second_start = omp_get_wtime();
    for (const auto& [begin, end] : held) move(begin, end);
    loop.max_d2[static_cast<std::size_t>(t)] = max_d2;
    if (team == threads) {
      loop.split.record(t, own_first_phase + (omp_get_wtime() - second_start));
    } else if (t == 0) {
      timed = false;  // a smaller team than asked for (nested, or limited): no lesson
    }
  }
  if (threads > 1 && timed) loop.split.rebalance(threads, blocks);
  return *std::max_element(loop.max_d2.begin(), loop.max_d2.end());
}

}  // namespace dem
