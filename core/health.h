// Signs that a simulation has blown up: non-finite positions or velocities,
// or an overlap far beyond what a stable step allows. Checked between chunks
// of steps, so a bad run stops with a diagnosis instead of producing numbers.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "system.h"

namespace dem {

struct BlowUp {
  enum class Kind { NonFinite, Overlap };
  Kind kind = Kind::NonFinite;
  std::int64_t particle_id = -1;  // stable id of the worst particle
  double value = 0.0;             // overlap / smaller radius (Overlap)
  std::string what;               // one sentence for the user
};

// max_overlap: largest overlap accepted, as a share of the smaller radius of the pair.
std::optional<BlowUp> findBlowUp(const System& system, double max_overlap);

}  // namespace dem
