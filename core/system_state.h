// Checkpoints of the engine: everything a System holds that influences later
// steps, so that a run resumed from a checkpoint is bitwise identical to one
// that never stopped (on any thread count).
//
// Saved: the contact law, SystemParams and MotionParams, every particle column
// (with flags, ids and the next id), the pair list and the wall-contact list
// with their histories and per-slot results, the positions and indices at the
// last neighbour build, every field of every wall, and the clock and counters.
// Not saved: the cell grid, which is rebuilt from positions before any use.
#pragma once

#include <cstdint>

#include "state_stream.h"
#include "system.h"

namespace dem {

// The version of the engine state this build writes and reads.
std::uint32_t systemStateVersion();

// Writes the engine's blocks. The caller may write its own after them, then
// calls out.finish().
void saveSystemState(const System& s, StateWriter& out);

// Restores a System built the same way as the saved one, with the same number
// of walls already added (their fields are then overwritten from the
// checkpoint; the contact law and parameters are replaced by the saved ones).
// Throws StateError, leaving s unchanged, when the blocks do not hold a
// consistent engine state or the wall count differs. Damage inside the
// elements is caught only by in.finish(), which covers the whole stream: a
// system whose finish() throws must be discarded.
void loadSystemState(System& s, StateReader& in);

}  // namespace dem
