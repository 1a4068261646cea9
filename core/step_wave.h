// Several steps in one sweep over the particles, on one thread: a wave.
// Front k of a wave computes step t + k block by block, as the fused step
// does (a block's pairs, then its particles' motion), and trails front k - 1
// by the blocks that its pairs reach. Beyond the L3 a step moves about 1 kB a
// particle through memory; in a wave the fronts after the first find most of
// it still in cache, as front 0 read or wrote it a few blocks before
// (docs/performance.md, "Waves of steps").
//
// Why it is valid: a pair's first member comes before its second, so front k
// may compute the rows of block b once front k - 1 has moved every block that
// block b's candidates reach (WaveReach): the rows then read only positions
// of step t + k, and no later row of front k - 1 reads a particle that front
// k moves. The gathers of front k - 1 read the results of rows that front k
// has not yet recomputed for the same reason.
//
// Every front but the first reads positions that front k - 1 wrote. Before
// computing block b's rows, front k checks that no particle within their
// reach has moved farther since the lists' refresh than the lists allow; if
// one has, the lists are updated at once (a refresh or a search, in the
// order the particles have: System::updateListsInWave), with the particles at
// the steps their fronts have reached. A list built then is as valid as one
// built between steps (a pair is listed if close at the positions of the
// update, and each particle's displacement is measured from its own), and
// keeps every pair that carries a force, as some particles have yet to gather
// them. Neither when the lists are updated nor the order of the cell
// searches changes the bits (System::kOrderCheckInterval), so a wave gives
// the bits of its steps one at a time.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "pair_forces.h"
#include "parallel.h"
#include "particle_update.h"

namespace dem {

// Steps in a wave. On a Zen 5 three were fastest at 512k and 1M spheres on
// one thread (two and four 5-10 % slower at 1M, six slower than none:
// docs/performance.md, "Waves of steps").
inline constexpr int kWaveSteps = 3;

// For each block of particles the last block that the candidates of its rows
// and of every earlier block's rows reach (so never decreasing).
inline std::vector<std::size_t> waveReach(const CandidateList& candidates, std::size_t n) {
  const std::size_t blocks = (n + kBlockSize - 1) / kBlockSize;
  std::vector<std::size_t> reach(blocks);
  std::size_t last = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    last = std::max(last, b);
    for (std::size_t i = b * kBlockSize; i < std::min(n, (b + 1) * kBlockSize); ++i) {
      const std::int32_t end = candidates.row_start[i + 1];
      if (end > candidates.row_start[i])
        last =
            std::max(last, static_cast<std::size_t>(candidates.second[static_cast<std::size_t>(end) - 1]) / kBlockSize);
    }
    reach[b] = last;
  }
  return reach;
}

// What a wave reads and writes of the system. The lists are read through
// these references again after every update.
struct WaveParts {
  ParticleStore& particles;
  PairList& pairs;
  const CandidateList& candidates;
  WallContactList& wall_contacts;
  const BuildPositions& built_at;
};

// What a wave found: how far the particles moved in its last step and since
// the last refresh (PassDisplacement, both measured), the last front that
// updated the lists (-1: none) and how many updates there were.
struct WaveOutcome {
  PassDisplacement last_step;
  int last_update_front = -1;
  int updates = 0;
};

// The pairs that carry a force and that a front has computed but not yet
// gathered in full: the first member's block behind the front, the second's
// not (fronts[f] is front f's next block).
inline std::size_t pendingPairs(const PairList& pairs, const std::vector<std::size_t>& fronts) {
  std::size_t count = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!pairs.carriesForce(k)) continue;
    const std::size_t first = static_cast<std::size_t>(pairs.first[k]) / kBlockSize;
    const std::size_t second = static_cast<std::size_t>(pairs.second[k]) / kBlockSize;
    for (const std::size_t next : fronts)
      if (first < next && second >= next) {
        ++count;
        break;
      }
  }
  return count;
}

// One wave of walls_at.size() steps; walls_at[k] are the walls at step t + k.
// `allowed2` (m^2) is the largest squared displacement since the refresh the
// lists allow; update(k) updates the lists with the walls of front k and
// returns the new allowance.
template <class Law, class Update>
WaveOutcome stepWave(const Law& law, const MotionParams& motion, const std::vector<std::vector<Wall>>& walls_at,
                     WaveParts parts, double allowed2, Update&& update) {
  const int fronts = static_cast<int>(walls_at.size());
  const std::size_t n = parts.particles.size();
  const std::size_t blocks = (n + kBlockSize - 1) / kBlockSize;
  parts.wall_contacts.prepareChunkTotals(chunkCount(n), walls_at.front().size());
  std::vector<std::size_t> reach = waveReach(parts.candidates, n);
  auto pv = detail::pairKernelView<Law::kHistorySize>(parts.particles, parts.pairs);
  auto v = detail::particleKernelView(parts.pairs, parts.built_at, parts.particles, true);
  // [front][block]: the largest squared displacement since the refresh the
  // front measured as it moved the block.
  std::vector<std::vector<double>> moved2(static_cast<std::size_t>(fronts), std::vector<double>(blocks, 0.0));
  std::vector<std::size_t> next(static_cast<std::size_t>(fronts), 0);  // [front]: its next block
  WaveOutcome outcome;
  const auto frontAt = [&](int k) -> std::size_t& { return next[static_cast<std::size_t>(k)]; };
  // The furthest front that may go on, trailing fronts first (the fronts then
  // stay close, and so does what they read); -1 once the last is done.
  const auto frontToMove = [&]() -> int {
    for (int k = fronts - 1; k > 0; --k) {
      const std::size_t b = frontAt(k), ahead = frontAt(k - 1);
      if (b < blocks && (ahead >= blocks || ahead > reach[b])) return k;
    }
    return frontAt(0) < blocks ? 0 : -1;
  };
  for (int k = frontToMove(); k >= 0; k = frontToMove()) {
    const std::size_t b = frontAt(k);
    if (k > 0) {
      const auto& before = moved2[static_cast<std::size_t>(k - 1)];
      const double worst = *std::max_element(before.begin() + static_cast<std::ptrdiff_t>(b),
                                             before.begin() + static_cast<std::ptrdiff_t>(reach[b]) + 1);
      if (worst > allowed2) {
        // An update keeps every pair that carries a force while its members
        // are within the skin (pair_list.h); one lost, its second member
        // would never gather it.
        const std::size_t pending = pendingPairs(parts.pairs, next);
        allowed2 = update(k);
        if (pendingPairs(parts.pairs, next) < pending)
          throw std::runtime_error(
              "a particle moved farther than the neighbour skin within a wave of steps, away from a contact "
              "whose force a partner had yet to take: the time step is too large for the skin (run with a "
              "smaller time step or a larger skin, or one step at a time: System::WaveSchedule::Never)");
        outcome.last_update_front = k, ++outcome.updates;
        // Every position is where the updated lists were built.
        for (auto& front : moved2) std::fill(front.begin(), front.end(), 0.0);
        reach = waveReach(parts.candidates, n);
        pv = detail::pairKernelView<Law::kHistorySize>(parts.particles, parts.pairs);
        v = detail::particleKernelView(parts.pairs, parts.built_at, parts.particles, true);
        parts.wall_contacts.prepareChunkTotals(chunkCount(n), walls_at.front().size());
        continue;  // the reach may have grown: choose again
      }
    }
    const std::size_t begin = b * kBlockSize, end = std::min(n, begin + kBlockSize);
    const std::int32_t* row = parts.pairs.row_start.data();
    if (row[begin] < row[end])
      detail::pairBlock(law, pv, motion.dt, static_cast<std::size_t>(row[begin]), static_cast<std::size_t>(row[end]));
    const PassDisplacement d =
        detail::particleBlock(law, motion, walls_at[static_cast<std::size_t>(k)], parts.wall_contacts, v, begin, end);
    moved2[static_cast<std::size_t>(k)][b] = d.since_refresh2;
    if (k + 1 == fronts) outcome.last_step.step2 = std::max(outcome.last_step.step2, d.step2);
    ++frontAt(k);
  }
  // Measured from the last update's positions where that came after the move.
  const auto& last = moved2.back();
  outcome.last_step.since_refresh2 = last.empty() ? 0.0 : *std::max_element(last.begin(), last.end());
  return outcome;
}

}  // namespace dem
