// How a step knows that no particle has moved far enough to make the
// neighbour lists stale, without reading every particle's build position at
// every step.
//
// The lists hold while the largest displacement since the force list's
// refresh, D, as the step measures it from the positions at the builds (36
// bytes a particle), stays below what System::neighboursStale and
// System::forceListStale allow. Measuring it at every step cost a step on one
// thread 2-4 % (docs/performance.md). But a particle cannot get farther than it was
// plus what it moved in the step, so a step that does not measure adds (a
// bound of) the largest distance any particle moved in it, which the pass has
// in registers, to D, kept as a bound. The step measures again only when the
// bound could make a list look stale (System::stepMeasuresDisplacement), and a
// bound that looks stale is measured before a refresh or a cell search is
// decided. The bound is never below what a measure would give, so every
// refresh and search falls on the step where measuring every step puts it:
// the same bits.
#pragma once

#include <algorithm>
#include <cmath>

namespace dem {

// What a particle pass learns of the particles' travel, m^2.
struct PassDisplacement {
  // The largest squared displacement since the force list's refresh, from
  // the build positions: only when the pass was asked to measure it (0 otherwise).
  double since_refresh2 = 0.0;
  // At least the largest squared distance a particle moved in this pass,
  // from its records before and after the move (m^2; with whole records, the
  // sum over x, y and z of the largest squared component).
  double step2 = 0.0;

  PassDisplacement larger(const PassDisplacement& o) const {
    return {std::max(since_refresh2, o.since_refresh2), std::max(step2, o.step2)};
  }
};

// A bound of D after a step that moved no particle farther than sqrt(step2)
// (m^2), from `bound` before it (m). `slack` (m), added when the bound starts
// from a measure or from a refresh's zero: how far a later measure may lie
// above the distance from the position at the refresh, as the measure works
// from the single-precision offsets (their rounding, up to 2^-25 of the skin
// a component) and rounds its own differences (a few units in the last place
// of the skin). Each move is the difference of the rounded positions before
// and after it, squared and summed in double: within a few units in the last
// place (2^-53) of the true one, which 2^-48 of the sum covers with room to spare.
inline double boundAfterStep(double bound, double step2, double slack) {
  constexpr double kRounding = 1.0 + 0x1p-48;
  return (bound + slack + std::sqrt(step2)) * kRounding;
}

}  // namespace dem
