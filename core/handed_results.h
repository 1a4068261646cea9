// The results of the pairs across the fused step's cut between two threads,
// handed from the thread that computes them to the one that gathers them.
//
// Why: a slot across the cut is written by one core and read by the other at
// every step, so its cache line crosses between them twice a step (the reader
// fetching it, the writer taking it back). On a 2-core VM whose cores were
// 300-430 ns apart a round trip, those lines cost the 15k race step an eighth
// of its time (docs/performance.md). Instead, the computing thread copies the
// results into a buffer of the gathering thread, packed in the order that
// thread's gather reads them: the slot lines stay in their writer's cache, and
// only the buffer's lines cross. (Streaming stores into the buffer were no
// faster there, and a variant with them 5 % slower while the cores were near.)
//
// Thread t's handed results are the partner slots of its particles that lie
// in earlier threads' rows (below row_start of its first particle), in gather
// order: particle by particle, each particle's ascending. Those come first
// among a particle's partner slots, as the rows of earlier threads come before
// its own. The copies are bitwise, so the gather sums the same bits.
#pragma once

#include <cstddef>
#include <cstdint>

#include "aligned_vector.h"
#include "pair_list.h"

namespace dem {

struct HandedResults {
  std::uint64_t list_serial = 0;     // PairList::serial the entries were found in (0: none)
  std::size_t begin = 0, end = 0;    // the thread's particles they were found for
  std::int32_t below = 0;            // a partner slot below this is handed
  AlignedVector<std::int32_t> slot;  // [entry]: the slot it copies, in gather order
  AlignedVector<PairResult> result;  // [entry]: the copy

  bool foundFor(std::uint64_t serial, std::size_t b, std::size_t e) const {
    return list_serial == serial && begin == b && end == e;
  }

  // The handed slots of particles [b, e) of list `v` (a list whose serial is `serial`).
  void find(const SlotView& v, std::uint64_t serial, std::size_t b, std::size_t e) {
    list_serial = serial, begin = b, end = e;
    below = v.row[b];
    const auto forEachHanded = [&](auto&& body) {
      for (std::size_t i = b; i < e; ++i)
        for (std::int32_t q = v.partner_start[i]; q < v.partner_start[i + 1] && v.partner_slot[q] < below; ++q)
          body(v.partner_slot[q]);
    };
    std::size_t count = 0;
    forEachHanded([&count](std::int32_t) { ++count; });
    // Exactly as much room as they need (no doubling), as the memory per particle counts it.
    slot.reserve(count), result.reserve(count);
    slot.clear();
    forEachHanded([this](std::int32_t k) { slot.push_back(k); });
    result.resize(count);
  }

  // Copies the results of the entries whose slot lies in [from, to), the
  // rows of the calling thread.
  void copyFrom(const PairResult* results, std::int32_t from, std::int32_t to) {
    for (std::size_t c = 0; c < slot.size(); ++c)
      if (slot[c] >= from && slot[c] < to) result[c] = results[slot[c]];
  }
};

}  // namespace dem
