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
// block b's candidates reach (waveReach): the rows then read only positions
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
#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "pair_forces.h"
#include "parallel.h"
#include "particle_update.h"

namespace dem {

// Steps in a wave. On a Zen 5 three were fastest at 512k and 1M spheres on
// one thread in a scratch build (two and four 12 % and 6 % slower at 1M,
// six slower than none: docs/performance.md, "Waves of steps").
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

// What a wave found: the largest squared distance a particle moved in its
// last step (m^2), a bound of the largest squared displacement since the
// lists' last update (m^2, rounded up), the last front that updated the
// lists (-1: none) and how many updates there were.
struct WaveOutcome {
  double last_step2 = 0.0;
  double displacement_bound2 = 0.0;
  int last_update_front = -1;
  int updates = 0;
};

// How far the particles may have moved since the refresh when the wave
// starts: a bound or a measure (m), and the offsets' rounding (m) that a
// bound takes on once when it starts from a measure (displacement_watch.h).
struct WaveStart {
  double bound = 0.0;
  bool from_measure = true;
  double slack = 0.0;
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
// `reach` is waveReach of the candidates (kept between waves; found again
// after a search in the wave). `allowed2` (m^2) is the largest squared
// displacement since the refresh the lists allow; update(k) updates the
// lists with the walls of front k and returns the new allowance.
//
// Each block keeps a bound of its particles' displacement since the refresh,
// as the step does for all (displacement_watch.h): each move adds the
// largest distance a particle of the block moved, which the pass has in
// registers. Reading the build positions at every front instead cost the
// wave at 1M spheres about a tenth. A bound over the allowance is measured
// for its block before it decides anything, so every update falls where the
// measures put it.
template <class Law, class Update>
WaveOutcome stepWave(const Law& law, const MotionParams& motion, const std::vector<std::vector<Wall>>& walls_at,
                     WaveParts parts, std::vector<std::size_t>& reach, WaveStart start, double allowed2,
                     Update&& update) {
  const int fronts = static_cast<int>(walls_at.size());
  const std::size_t n = parts.particles.size();
  const std::size_t blocks = (n + kBlockSize - 1) / kBlockSize;
  parts.wall_contacts.prepareChunkTotals(chunkCount(n), walls_at.front().size());
  auto pv = detail::pairKernelView<Law::kHistorySize>(parts.particles, parts.pairs);
  auto v = detail::particleKernelView(parts.pairs, parts.built_at, parts.particles, false);
  std::vector<double> bound(blocks, start.bound);                      // [block] m
  std::vector<char> from_measure(blocks, start.from_measure);          // [block]: the next move adds the slack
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
  // Whether the particles within block b's reach may have moved too far for
  // the lists: each bound over the allowance measured first.
  const auto tooFar = [&](std::size_t b) {
    bool far = false;
    for (std::size_t c = b; c <= reach[b]; ++c) {
      if (bound[c] * bound[c] <= allowed2) continue;
      double measured2 = 0.0;
      for (std::size_t i = c * kBlockSize; i < std::min(n, (c + 1) * kBlockSize); ++i)
        measured2 = std::max(measured2, detail::displacementSinceRefresh2(v, i));
      bound[c] = std::sqrt(measured2), from_measure[c] = true;
      far = far || measured2 > allowed2;
    }
    return far;
  };
  for (int k = frontToMove(); k >= 0; k = frontToMove()) {
    const std::size_t b = frontAt(k);
    if (k > 0 && tooFar(b)) {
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
      std::fill(bound.begin(), bound.end(), 0.0);
      std::fill(from_measure.begin(), from_measure.end(), 1);
      reach = waveReach(parts.candidates, n);
      pv = detail::pairKernelView<Law::kHistorySize>(parts.particles, parts.pairs);
      v = detail::particleKernelView(parts.pairs, parts.built_at, parts.particles, false);
      parts.wall_contacts.prepareChunkTotals(chunkCount(n), walls_at.front().size());
      continue;  // the reach may have grown: choose again
    }
    const std::size_t begin = b * kBlockSize, end = std::min(n, begin + kBlockSize);
    const std::int32_t* row = parts.pairs.row_start.data();
    if (row[begin] < row[end])
      detail::pairBlock(law, pv, motion.dt, static_cast<std::size_t>(row[begin]), static_cast<std::size_t>(row[end]));
    const PassDisplacement d =
        detail::particleBlock(law, motion, walls_at[static_cast<std::size_t>(k)], parts.wall_contacts, v, begin, end);
    bound[b] = boundAfterStep(bound[b], d.step2, from_measure[b] ? start.slack : 0.0), from_measure[b] = false;
    if (k + 1 == fronts) outcome.last_step2 = std::max(outcome.last_step2, d.step2);
    ++frontAt(k);
  }
  double largest = 0.0;
  for (const double d : bound) largest = std::max(largest, d);
  // Squared and rounded up, so that its root is never below the bound.
  outcome.displacement_bound2 = largest * largest * (1.0 + 0x1p-50);
  return outcome;
}

}  // namespace dem
