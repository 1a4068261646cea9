// How a step knows that no particle has moved far enough to make the
// neighbour lists stale, without reading every particle's build position at
// every step.
//
// The lists hold while the largest displacement since the force list's
// refresh, D, stays below what System::displacementAllowance allows. Measuring
// D reads the positions at the build (36 bytes a particle) and costs a step on
// one thread about 5 % (docs/performance.md). But a particle cannot get
// farther than D plus what it moved in the step, so a step that does not
// measure adds (a bound of) the largest distance any particle moved in it,
// which the pass has in registers, to D, kept as a bound. The step measures again only when
// the bound could reach the allowance, and a stale-looking bound is measured
// before a refresh or rebuild is decided. Every refresh and rebuild therefore
// falls on the step it would fall on if every step measured: the same bits.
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

// A bound of D after a step that moved no particle farther than sqrt(step2),
// from `bound` before it (both m). Each move is the difference of the rounded
// positions before and after it, squared and summed in double: the computed
// values are within a few units in the last place (2^-53) of the true ones,
// so 2^-48 of the sum covers them with room to spare.
inline double boundAfterStep(double bound, double step2) {
  constexpr double kRounding = 1.0 + 0x1p-48;
  return (bound + std::sqrt(step2)) * kRounding;
}

}  // namespace dem
