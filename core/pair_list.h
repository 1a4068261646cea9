// The neighbour lists, in two levels. The candidate list holds every pair of
// particles (i, j), i < j, whose surfaces were closer than the skin at the last
// cell search. The force list, refreshed from it far more often, holds those
// closer than a much smaller gap, each stored once with the contact's history
// and its force in the pair's own slot. Only force-list pairs are evaluated:
// in a dense packing under the usual skin most candidates are not touching,
// and a vectorised kernel pays as much for them as for a contact.
//
// Force accumulation is lock-free by design: the pair pass writes each pair's
// force into its slot, and each particle then gathers its own slots, first as
// the pair's first member (row_start), then as its second (partner_slot), in a
// fixed order. No two threads ever write the same memory.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cassert>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "aligned_vector.h"
#include "cell_grid.h"
#include "particle_store.h"

namespace dem {

// What a contact does: the force on the pair's first particle (N) and
// normal x force (N), whose product with a particle's own radius is the torque
// the contact gives it (both members get the same sign).
struct PairResult {
  double force[3];
  double arm[3];
};
static_assert(sizeof(PairResult) == 6 * sizeof(double), "the gather reads a slot as six contiguous doubles");

// Partner entries whose results the fused step forwarded (forwarded_results.h),
// chunk by chunk (parallel.h's kChunkSize particles): chunk c's particles
// gather the copies [far_chunk_start[c], far_chunk_start[c + 1]) first, then
// the slots near_slot[near_chunk_start[c] .. near_chunk_start[c + 1]), near
// entry q's particle the chunk's first plus near_owner[q].
struct ForwardedEntries {
  const std::int32_t* near_slot;
  const std::uint8_t* near_owner;
  const std::int32_t *near_chunk_start, *far_chunk_start, *owner;
  const PairResult* result;
};

// What the gather reads of a force list: each particle's own slots and its
// partner slots. The step and the measurements sum through this one function,
// so a particle's net force is the same bits wherever it is computed.
struct SlotView {
  const std::int32_t *row, *partner_start, *partner_slot;
  const PairResult* slot;
  const std::int32_t *first, *second;  // the members of each slot
  // A thread of the fused step reads the partner slots below handed_below
  // (rows of earlier threads) not where they lie but from the copies handed
  // to it (handed_results.h), in turn: *handed_next is the next, and moves on.
  std::int32_t handed_below = 0;
  const PairResult** handed_next = nullptr;
  // With `forwarded`, the segmented gather (slot_sums.h) reads the partner
  // entries from there instead; accumulate() does not.
  const ForwardedEntries* forwarded = nullptr;
  // With `forwarded`, the fused step's own and near slot results: slot k's at
  // ring[k & ring_mask] (a thread's ring, result_rings.h; or `slot`, mask all
  // ones), but the slots of earlier threads' rows, [0, list_slot_end), in
  // `slot`, read only by the particles below list_reader_end.
  const PairResult* ring = nullptr;
  std::size_t ring_mask = ~std::size_t{0};
  std::int32_t list_slot_end = 0;
  std::size_t list_reader_end = 0;

  // Where partner slot k's result is read, given the next handed copy h;
  // moves h on past it if it was handed. A select, not a branch: a
  // particle's handed slots are its first few, a random number.
  const PairResult* partnerResult(std::int32_t k, const PairResult*& h) const {
    const bool handed = k < handed_below;
    const PairResult* at = handed ? h : slot + k;
    h += handed;
    return at;
  }

  // Adds particle i's pair forces to f (N) and their arms to a (N; times the
  // radius: torque), own slots first, then partner slots, each ascending.
  // A slot is read as three pairs of doubles, (f0, f1), (f2, a0), (a1, a2);
  // each component is still summed in slot order, so the bits are those of
  // a sum component by component.
  void accumulate(std::size_t i, double f[3], double a[3]) const {
    assert(!forwarded && "forwarded entries are read by sumSlotsOfBlock only");
    using Two = double __attribute__((vector_size(16)));
    Two s01 = {f[0], f[1]}, s2a0 = {f[2], a[0]}, sa12 = {a[1], a[2]};
    const auto load = [](const double* p) {
      Two t;
      std::memcpy(&t, p, sizeof t);
      return t;
    };
    for (std::int32_t k = row[i]; k < row[i + 1]; ++k) {
      const double* r = slot[k].force;  // force[3] then arm[3], contiguous
      s01 += load(r), s2a0 += load(r + 2), sa12 += load(r + 4);
    }
    // As second member: minus the force, plus the arm.
    const Two minus = {-1.0, -1.0}, minus_plus = {-1.0, 1.0};
    const auto subtract = [&](const double* r) {
      s01 += minus * load(r), s2a0 += minus_plus * load(r + 2), sa12 += load(r + 4);
    };
    if (handed_next) {
      const PairResult* h = *handed_next;
      for (std::int32_t s = partner_start[i]; s < partner_start[i + 1]; ++s)
        subtract(partnerResult(partner_slot[s], h)->force);
      *handed_next = h;
    } else {
      for (std::int32_t s = partner_start[i]; s < partner_start[i + 1]; ++s) subtract(slot[partner_slot[s]].force);
    }
    f[0] = s01[0], f[1] = s01[1], f[2] = s2a0[0];
    a[0] = s2a0[1], a[1] = sa12[0], a[2] = sa12[1];
  }
};

// Pairs found by the cell search, in rows of their first particle; each row
// ascending in the second.
struct CandidateList {
  AlignedVector<std::int32_t> second;     // the pair's second particle, row by row
  AlignedVector<std::int32_t> row_start;  // n + 1: row i is [row_start[i], row_start[i + 1])

  std::size_t size() const { return second.size(); }
};

// Its arrays are filled whole by buildPairList's parallel passes and by
// refreshPairList, so they skip the serial zero fill of a resize
// (aligned_vector.h).
struct PairList {
  // Slot k holds the pair (first[k], second[k]), first < second.
  FillLaterVector<std::int32_t> first, second;
  FillLaterVector<std::int32_t> row_start;       // n + 1: slots where particle i is first
  FillLaterVector<std::int32_t> partner_start;   // n + 1: range of partner_slot for particle j
  FillLaterVector<std::int32_t> partner_slot;    // slots where particle j is second, ascending
  std::vector<FillLaterVector<double>> history;  // one column per history component of the law
  // Written by the pair pass, one record per slot, so the gather reads one
  // cache line per contact rather than six.
  FillLaterVector<PairResult> result;
  // Tells lists apart for caches of their structure (fused_step.h): every
  // new list gets a new one; a copy keeps it (the same pairs at the time).
  std::uint64_t serial = nextSerial();

  static std::uint64_t nextSerial() {
    static std::atomic<std::uint64_t> last{0};
    return ++last;
  }
  std::size_t size() const { return first.size(); }
  SlotView slots() const {
    return {row_start.data(), partner_start.data(), partner_slot.data(), result.data(), first.data(), second.data()};
  }
  Eigen::Vector3d forceOnFirst(std::size_t k) const {
    return {result[k].force[0], result[k].force[1], result[k].force[2]};
  }
  bool carriesForce(std::size_t k) const {
    return result[k].force[0] != 0.0 || result[k].force[1] != 0.0 || result[k].force[2] != 0.0;
  }
};

// Every pair within `skin` (a gap between surfaces, m), from particles already
// in grid order.
void buildCandidateList(const ParticleStore& particles, const CellGrid& grid, double skin, CandidateList& out);

// A list that buildPairList makes holds room for more slots, so that the
// refreshes after it, whose lists mostly grow by a few tens of slots, fit in
// its arrays (refreshPairList): 1/256 of the list (0.8 bytes a particle at
// 30k) and kSlotRoomMinimum slots.
inline constexpr std::size_t kSlotRoomDivisor = 256;
inline constexpr std::size_t kSlotRoomMinimum = 64;

// Whether a force list's result array holds its last step's pair forces. A
// step that kept them in rings (result_rings.h) left older ones there, and
// which rows it wrote anyway depends on the threads' split: a new list then
// neither carries those results nor keeps a pair for them.
enum class PastResults : std::uint8_t { Current, Stale };

// The force list: the candidates whose surfaces are closer than `gap` (m),
// in candidate order, with every contact history carried over from
// `previous`. new_to_old maps each current particle index to its index when
// `previous` was built (-1: a particle with no past); empty: the same order.
void buildPairList(const ParticleStore& particles, const CandidateList& candidates, double gap, int history_size,
                   std::span<const std::int32_t> new_to_old, const PairList& previous, PairList& out,
                   PastResults past_results = PastResults::Current);

// The same refresh in the list's own arrays, when the candidates are those
// the list was built from and the new list fits the arrays' capacity (a list
// grows only by a fresh build). Gives the same list as buildPairList with the
// same particle order; false, and the list untouched, where it cannot.
bool refreshPairList(const ParticleStore& particles, const CandidateList& candidates, double gap, int history_size,
                     PairList& list, PastResults past_results = PastResults::Current);

// Fills the partner slots (partner_start, partner_slot) from the rows: for
// each particle the slots where it is the second member, ascending, so the
// gather's order is fixed.
void transposePairList(PairList& list);

}  // namespace dem
