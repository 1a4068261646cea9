// The pair forces of a block of particles summed in one flat pass over the
// block's slots (a segmented sum), instead of one short loop per particle:
// rows of 0 to 6 slots end at random, and once a core holds more particles
// than its branch predictor can learn the exits of (particle_update.h), each
// exit costs more than the row's additions. Each slot is added to its
// particle's sum where that sum lies in the block's buffer: consecutive slots
// of one particle wait on each other's stores (the load is forwarded from the
// store before it), slots of different particles do not, and no slot needs a
// select. (The pass until 2026-12-23 kept a running sum in registers and
// restarted it at each new particle by a select on the entry's owner: its
// race step 4-5 % slower on one thread, its particle pass 12 %;
// docs/performance.md, "Slot sums added in place".)
// Each particle's sum runs in the order of SlotView::accumulate (own slots,
// then partner slots, each ascending), so its bits are the same.
#pragma once

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <cstdint>

#include "pair_list.h"
#include "parallel.h"
#include "record_math.h"

namespace dem {

// Particles a block sums at most.
inline constexpr std::size_t kSlotSumBlock = 128;

// How many partner entries ahead of the one it adds the partner sum asks for
// the slot, when asked to (about 27 particles ahead). A partner slot lies in
// its first member's row, which for a few entries in a hundred is far back
// along the curve: beyond the L3 each of those loads waited about 100 TSC
// cycles (docs/performance.md, "Far partners beyond the L3"). Asked for entry
// by entry, inside the loop: a burst of requests for the next chunk's slots,
// before its gather, did nothing measurable (why, this VM has no counters to tell).
inline constexpr std::size_t kPartnerPrefetchDistance = 64;

// Doubles per particle in a sum: (f0, f1, f2, a0) then (a1, a2), force and
// arm as a slot holds them; two lanes unused, so that each sum is aligned.
inline constexpr std::size_t kSumStride = 8;

// A block's sums, one aligned line a particle.
struct BlockSlotSums {
  alignas(64) double data[kSumStride * kSlotSumBlock];

  // Particle m's force (N) and arm sum (N).
  double* sum(std::size_t m) { return data + kSumStride * m; }
  const double* sum(std::size_t m) const { return data + kSumStride * m; }
};

namespace detail {

// Asks for the slot of partner entry q, and for its second member (the
// entry's particle), both where they lie.
inline void prefetchPartnerSlot(const SlotView& v, std::size_t q) {
  const std::int32_t k = v.partner_slot[q];
  const char* slot = reinterpret_cast<const char*>(v.slot + k);
  __builtin_prefetch(slot), __builtin_prefetch(slot + sizeof(PairResult) - 1), __builtin_prefetch(v.second + k);
}

// For q in [from, to): adds (or, kPartner, subtracts the force and adds the
// arm of) the result results[slot_of(q) & mask] to the sum of particle
// owner_of(q) - begin; a partner slot read where SlotView::partnerResult says
// (kHanded), or, kEarlyFromList, one below v.list_slot_end from v.slot. With kPrefetch (partner
// entries only) it asks for the slot kPartnerPrefetchDistance entries on, below
// entry `prefetch_before`. Entries of one particle are consecutive. Always
// inlined (as is its caller's lambda): once system.cpp also held the waves
// of steps, g++ 12 left the prefetching variant out of line.
template <bool kPartner, bool kHanded, bool kPrefetch, bool kEarlyFromList = false, class SlotOf, class OwnerOf>
[[gnu::always_inline]] inline void addSlotsToSums(const SlotView& v, const PairResult* results, std::size_t from,
                                                  std::size_t to, SlotOf slot_of, OwnerOf owner_of, std::size_t begin,
                                                  BlockSlotSums& out, std::size_t prefetch_before = 0,
                                                  std::size_t mask = ~std::size_t{0}) {
  // The second member's force lanes change sign (an exact flip of the sign
  // bit, off the chain of additions); its arm lane does not.
  const RecordMask sign_bits = kPartner ? RecordMask{INT64_MIN, INT64_MIN, INT64_MIN, 0} : RecordMask{};
  static_assert(kPartner || !kHanded, "only partner slots are handed");
  static_assert(kPartner || !kPrefetch, "only partner slots are asked for ahead");
  const PairResult* h = kHanded ? *v.handed_next : nullptr;
  for (std::size_t q = from; q < to; ++q) {
    if constexpr (kPrefetch) prefetchPartnerSlot(v, std::min(q + kPartnerPrefetchDistance, prefetch_before - 1));
    const std::int32_t k = slot_of(q);
    // force[3] then arm[3], contiguous
    const PairResult* at = results + (static_cast<std::size_t>(k) & mask);
    if constexpr (kEarlyFromList) at = k < v.list_slot_end ? v.slot + k : at;
    const double* r = kHanded ? v.partnerResult(k, h)->force : at->force;
    double* s = out.sum(static_cast<std::size_t>(owner_of(q)) - begin);
    storeRecord(s, loadRecord(s) + reinterpret_cast<Record>(reinterpret_cast<RecordMask>(loadRecord(r)) ^ sign_bits));
    storeHalfRecord(s + 4, loadHalfRecord(s + 4) + loadHalfRecord(r + 4));
  }
  if (kHanded) *v.handed_next = h;
}

}  // namespace detail

// Sums the slots of particles [begin, end) (at most kSlotSumBlock) onto the
// starting forces the caller wrote into out.sum(i - begin) (arms zero); on
// return out.sum(i - begin) holds particle i's force and arm sums, the bits of
// SlotView::accumulate. With `partner_entries` (the list's count of partner
// entries, not 0) it asks for the partner slots ahead as it goes; not when
// it reads handed copies (those lists fit in cache). With v.forwarded (the
// fused step's, forwarded_results.h), [begin, end) is one chunk of parallel.h's,
// and it reads the chunk's partner entries from there.
// Always inlined into the gather: g++ 12 left it out of line after an
// unrelated change (45550f6), which cost the race step on one thread 1.5 %.
[[gnu::always_inline]] inline void sumSlotsOfBlock(const SlotView& v, std::size_t begin, std::size_t end,
                                                   BlockSlotSums& out, std::size_t partner_entries = 0) {
  const auto at = [](const std::int32_t* offsets, std::size_t i) { return static_cast<std::size_t>(offsets[i]); };
  // Own slots: slot q belongs to first[q]. With forwarding, in the ring
  // (a call of its own: the mask costs the race's step nothing).
  const bool ring = v.forwarded && v.ring;
  const auto own = [&](const PairResult* results, std::size_t mask) __attribute__((always_inline)) {
    detail::addSlotsToSums<false, false, false>(
        v, results, at(v.row, begin), at(v.row, end), [](std::size_t q) { return static_cast<std::int32_t>(q); },
        [&v](std::size_t q) { return v.first[q]; }, begin, out, 0, mask);
  };
  if (ring) {
    own(v.ring, v.ring_mask);
  } else {
    own(v.slot, ~std::size_t{0});
  }
  if (v.forwarded) {
    // The forwarded copies of the chunk's particles, then their other partner
    // slots: for each particle the order of its partner entries.
    const ForwardedEntries& fw = *v.forwarded;
    // One whole chunk (the store's last may be short): its entries are the chunk's.
    assert(begin % kChunkSize == 0 && end - begin <= kChunkSize && !v.handed_next);
    const std::size_t chunk = begin / kChunkSize;
    assert(fw.far_chunk_start[chunk] == fw.far_chunk_start[chunk + 1] ||
           static_cast<std::size_t>(fw.owner[fw.far_chunk_start[chunk + 1] - 1]) < end);
    detail::addSlotsToSums<true, false, false>(
        v, fw.result, at(fw.far_chunk_start, chunk), at(fw.far_chunk_start, chunk + 1),
        [](std::size_t e) { return static_cast<std::int32_t>(e); }, [&fw](std::size_t e) { return fw.owner[e]; }, begin,
        out);
    // The near slots: in the ring, or, for the particles that may read earlier
    // threads' slots, below list_slot_end in the force list.
    const auto near = [&]<bool kEarlyFromList>() __attribute__((always_inline)) {
      detail::addSlotsToSums<true, false, false, kEarlyFromList>(
          v, ring ? v.ring : v.slot, at(fw.near_chunk_start, chunk), at(fw.near_chunk_start, chunk + 1),
          [&fw](std::size_t q) { return fw.near_slot[q]; },
          [&fw, begin](std::size_t q) { return begin + fw.near_owner[q]; }, begin, out, 0,
          ring ? v.ring_mask : ~std::size_t{0});
    };
    if (ring && begin < v.list_reader_end) {
      near.template operator()<true>();
    } else {
      near.template operator()<false>();
    }
    return;
  }
  // Partner slots: entry q is the slot partner_slot[q], whose second member owns it.
  const auto partners = [&]<bool kHanded, bool kPrefetch>() __attribute__((always_inline)) {
    detail::addSlotsToSums<true, kHanded, kPrefetch>(
        v, v.slot, at(v.partner_start, begin), at(v.partner_start, end),
        [&v](std::size_t q) { return v.partner_slot[q]; }, [&v](std::size_t q) { return v.second[v.partner_slot[q]]; },
        begin, out, partner_entries);
  };
  if (v.handed_next) {
    partners.template operator()<true, false>();
  } else if (partner_entries > 0) {
    partners.template operator()<false, true>();
  } else {
    partners.template operator()<false, false>();
  }
}

}  // namespace dem
