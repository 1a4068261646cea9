// The results of far pairs forwarded to their second members' gather: copied,
// as the pair pass computes them, into an array in the order that gather
// reads them.
//
// Why: a pair's slot lies in its first member's row, and the second member
// gathers it later in the step. On the Morton curve a few pairs in a hundred
// join spheres tens of thousands apart, whose slot was written so long before
// the gather that at 1M particles it is back in memory; each such gather load
// waited about 100 TSC cycles (docs/performance.md, "Far partners beyond the
// L3"), and asking for it ahead (slot_sums.h) brought only part of that back.
// Forwarded, the pair pass writes each far result a second time while it is in
// cache, and the gather reads the copies in order, a stream the hardware
// fetches ahead. Timed in pairs on a Zen 5 (docs/performance.md, "Far results
// forwarded to their gather"): the 1M step 5-7 % faster on 1 and 2 threads.
//
// The entries forwarded are the partner entries whose slot's members lie more
// than `distance` apart in the store, and, for a step that keeps its results
// in rings (result_rings.h), those whose slot the ring could have overwritten
// by the time of their gather. For each particle those are the first of its
// partner entries (its partner slots ascend, and so do their first members),
// so the gather sums the forwarded copies and then the rest, each particle's
// in the order of SlotView::accumulate: the same bits. The copies are bitwise.
#pragma once

#include <cstddef>
#include <cstdint>

#include "aligned_vector.h"
#include "pair_list.h"
#include "parallel.h"

namespace dem {

// Beyond this many particles the fused step forwards the far results (up to
// it the threads hand the results across their cut over instead,
// handed_results.h, and the curve's far pairs are few). On a Zen 5, timed in
// pairs with and without: 128k 4 % faster on 1 thread (level on 2), 512k 3-5 %,
// 1M 5-7 % on 1 and 2.
// (fused_step.h asserts that the two sizes do not overlap.)
inline constexpr std::size_t kForwardFarResultsBeyondParticles = 65536;

// Slots whose members lie further apart than this are forwarded: in the 1M
// sweep packing 16,384 forwards 4.1 % of the partner entries, and a scratch
// prototype was as fast with it as with 4,096 (10 %) and 32,768 (3.2 %).
inline constexpr std::size_t kForwardDistance = 16384;

static_assert(kChunkSize <= 256, "a near entry's particle is a byte past its chunk's first");

struct ForwardedResults {
  std::uint64_t list_serial = 0;  // PairList::serial the entries were found in (0: none)
  std::size_t particles = 0, distance = 0, ring_slots = 0, ring_reach = 0;
  // Whether every particle's own slots stay in a ring of ring_slots until its
  // gather (result_rings.h); the step keeps its results in the list if not.
  bool ring_fits = false;
  AlignedVector<std::int32_t> near_slot;  // the partner entries not forwarded, in gather order
  // [near entry]: its particle less its chunk's first, so that the gather
  // need not read second[slot] to know whose sum an entry adds to (a load
  // the sum's address then waits on): the 1M step 2-4 % faster for it.
  AlignedVector<std::uint8_t> near_owner;
  AlignedVector<std::int32_t> near_chunk_start;  // [chunk]: its particles' first in near_slot; one more at the end
  AlignedVector<std::int32_t> far_chunk_start;   // [chunk]: its particles' first forwarded entry; one more at the end
  AlignedVector<std::int32_t> owner;             // [entry]: the particle that gathers it, ascending
  AlignedVector<PairResult> result;              // [entry]: the copy
  // The forwarded slots, ascending, and the entry each is copied to.
  AlignedVector<std::int32_t> copy_slot, copy_entry;
  // Each chunk of rows' first in copy_slot (find()'s scratch).
  AlignedVector<std::int32_t> copy_chunk_start;

  bool foundFor(std::uint64_t serial, std::size_t n, std::size_t g, std::size_t ring = 0, std::size_t reach = 0) const {
    return list_serial == serial && particles == n && distance == g && ring_slots == ring && ring_reach == reach;
  }

  // The entries of `list` (of n particles) whose slot's members lie more
  // than g apart, or, with `ring` (slots; 0: none), whose slot lies more
  // than `ring` slots below row_start[j + reach] for their particle j (so
  // that a ring of that many slots, and a pair pass at most `reach` rows
  // past j, keep the others: result_rings.h). Keeps its arrays' room for the next list.
  void find(const PairList& list, std::size_t n, std::size_t g, std::size_t ring = 0, std::size_t reach = 0);

  // Copies the results of the forwarded slots in [from, to), slot k's from
  // results[k & mask] (a ring's mask, or all ones for the force list).
  void copyFrom(const PairResult* results, std::int32_t from, std::int32_t to, std::size_t mask = ~std::size_t{0});

  // What the gather reads (SlotView::forwarded points at one).
  ForwardedEntries view() const {
    return {near_slot.data(),       near_owner.data(), near_chunk_start.data(),
            far_chunk_start.data(), owner.data(),      result.data()};
  }

  // Gives the arrays' memory back (while the step does not forward).
  void release() { *this = ForwardedResults{}; }

  std::size_t bytes() const;
};

}  // namespace dem
