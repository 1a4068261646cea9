// SCRATCH prototype: results of far pairs forwarded, in gather order (the
// second version, with the near entries in an array of their own).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <vector>

#include "aligned_vector.h"
#include "pair_list.h"

namespace dem {

inline std::size_t forwardDistanceFromEnv() {
  const char* v = std::getenv("DEM_FAR");
  return v ? static_cast<std::size_t>(std::atol(v)) : 0;
}

struct ForwardedResults {
  std::uint64_t list_serial = 0;
  std::size_t distance = 0;
  AlignedVector<std::int32_t> near_slot;         // partner entries not forwarded, gather order
  AlignedVector<std::int32_t> near_chunk_start;  // [chunk]: first near entry of the chunk's particles
  AlignedVector<std::int32_t> far_chunk_start;   // [chunk]: first forwarded entry
  AlignedVector<std::int32_t> owner;             // [entry], ascending
  AlignedVector<PairResult> result;              // [entry]
  AlignedVector<std::int32_t> copy_slot, copy_entry;  // by slot

  bool foundFor(std::uint64_t serial, std::size_t g) const { return list_serial == serial && distance == g; }

  void find(const PairList& list, std::size_t n, std::size_t g, std::size_t chunk) {
    list_serial = list.serial, distance = g;
    near_slot.clear(), owner.clear();
    near_chunk_start.clear(), far_chunk_start.clear();
    std::vector<std::int32_t> slots;
    for (std::size_t j = 0; j < n; ++j) {
      if (j % chunk == 0) {
        near_chunk_start.push_back(static_cast<std::int32_t>(near_slot.size()));
        far_chunk_start.push_back(static_cast<std::int32_t>(owner.size()));
      }
      for (std::int32_t q = list.partner_start[j]; q < list.partner_start[j + 1]; ++q) {
        const std::int32_t k = list.partner_slot[static_cast<std::size_t>(q)];
        if (static_cast<std::size_t>(list.first[static_cast<std::size_t>(k)]) + g < j) {
          owner.push_back(static_cast<std::int32_t>(j));
          slots.push_back(k);
        } else {
          near_slot.push_back(k);
        }
      }
    }
    near_chunk_start.push_back(static_cast<std::int32_t>(near_slot.size()));
    far_chunk_start.push_back(static_cast<std::int32_t>(owner.size()));
    result.resize(owner.size());
    if (std::getenv("DEM_FAR_SAY"))
      fprintf(stderr, "forwarded %zu of %zu entries (n %zu, g %zu)\n", owner.size(), list.partner_slot.size(), n, g);
    std::vector<std::int32_t> order(owner.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) { return slots[a] < slots[b]; });
    copy_slot.resize(order.size()), copy_entry.resize(order.size());
    for (std::size_t c = 0; c < order.size(); ++c) copy_slot[c] = slots[order[c]], copy_entry[c] = order[c];
  }

  void copyFrom(const PairResult* results, std::int32_t from, std::int32_t to) {
    const auto* b = std::lower_bound(copy_slot.data(), copy_slot.data() + copy_slot.size(), from);
    const auto* e = copy_slot.data() + copy_slot.size();
    for (; b != e && *b < to; ++b) result[copy_entry[b - copy_slot.data()]] = results[*b];
  }
};

}  // namespace dem
