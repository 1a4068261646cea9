// Loops over many contacts run their arithmetic over whole groups of lanes:
// a short range is padded with copies of its last contact, and results are
// copied out for the real ones only. Then no contact falls in a vectorised
// loop's scalar remainder, where the compiler may fuse multiplies and adds
// otherwise than in the vector body, so a contact's bits do not depend on
// where its range starts: on the step's schedule (the two passes' blocks of
// slots, the fused step's particle blocks and runs), which must not change a bit.
#pragma once

#include <cstddef>

namespace dem {

// A multiple of every vector width the engine is built for: 2, 4 and 8 doubles.
inline constexpr std::size_t kLaneGroup = 8;

// n rounded up to whole groups.
inline constexpr std::size_t wholeGroups(std::size_t n) { return (n + kLaneGroup - 1) / kLaneGroup * kLaneGroup; }

}  // namespace dem
