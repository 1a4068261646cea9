#include "forwarded_results.h"

#include <algorithm>

#include "parallel.h"

namespace dem {

namespace {

// Resizes v to `count`, with room for a little more: the next lists' counts
// differ by a few, and a plain resize would double the room past them.
template <class T>
void sizeTo(AlignedVector<T>& v, std::size_t count) {
  if (count > v.capacity()) v.reserve(count + count / kSlotRoomDivisor + kSlotRoomMinimum);
  v.resize(count);
}

}  // namespace

void ForwardedResults::find(const PairList& list, std::size_t n, std::size_t g, std::size_t ring, std::size_t reach) {
  list_serial = list.serial, particles = n, distance = g, ring_slots = ring, ring_reach = reach, ring_fits = false;
  if (n == 0) {
    near_slot.clear(), near_owner.clear(), owner.clear(), result.clear(), copy_slot.clear(), copy_entry.clear();
    near_chunk_start.assign(1, 0), far_chunk_start.assign(1, 0), copy_chunk_start.assign(1, 0);
    return;
  }
  const std::int32_t* row = list.row_start.data();
  const std::int32_t* first = list.first.data();
  const std::int32_t* second = list.second.data();
  const std::int32_t* partner_start = list.partner_start.data();
  const std::int32_t* partner_slot = list.partner_slot.data();
  const auto chunks = static_cast<std::size_t>(chunkCount(n));
  const auto chunkEnd = [n](std::size_t c) { return std::min(n, (c + 1) * kChunkSize); };
  // The newest slot the pair pass may have written when particle j gathers
  // lies below this (result_rings.h).
  const auto reachOf = [row, n, reach](std::int32_t j) {
    return row[std::min(n, static_cast<std::size_t>(j) + reach)];
  };
  // Whether slot k's members lie more than g apart, or a ring could have
  // overwritten it. Its partner entry then lies among the first of its
  // second member's (their slots ascend, and so do their first members, and
  // the ring's criterion holds below a slot of that particle's). The entries
  // and slots are sorted out without branches on it, as the counts per
  // particle are random.
  const auto forwards = [&](std::int32_t k) {
    const bool apart = static_cast<std::size_t>(second[k] - first[k]) > g;
    const bool past_ring = ring > 0 && static_cast<std::size_t>(reachOf(second[k]) - k) > ring;
    return apart || past_ring;
  };
  if (ring > 0) {
    // Own slots are read from the ring as they are: each row's first must last.
    std::size_t longest = 0;
#pragma omp parallel for schedule(static) reduction(max : longest)
    for (std::size_t j = 0; j < n; ++j)
      longest = std::max(longest, static_cast<std::size_t>(reachOf(static_cast<std::int32_t>(j)) - row[j]));
    ring_fits = longest <= ring;
  }
  // Counts of each chunk's particles' entries (partner entries) or slots
  // (rows) forwarded, then their sums: where each chunk's go. The same arrays
  // on any number of threads.
  const auto countAndSum = [&](const std::int32_t* offsets, const auto& slotOf, AlignedVector<std::int32_t>& start) {
    start.assign(chunks + 1, 0);
#pragma omp parallel for schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      std::int32_t count = 0;
      for (std::int32_t q = offsets[c * kChunkSize]; q < offsets[chunkEnd(c)]; ++q) count += forwards(slotOf(q));
      start[c + 1] = count;
    }
    for (std::size_t c = 0; c < chunks; ++c) start[c + 1] += start[c];
  };
  const auto partnerSlot = [partner_slot](std::int32_t q) { return partner_slot[q]; };
  const auto itself = [](std::int32_t k) { return k; };

  // The entries: forwarded ones in `owner`, the others in near_slot.
  countAndSum(partner_start, partnerSlot, far_chunk_start);
  near_chunk_start.resize(chunks + 1);
  for (std::size_t c = 0; c <= chunks; ++c)
    near_chunk_start[c] = partner_start[std::min(n, c * kChunkSize)] - far_chunk_start[c];
  const auto forwarded = static_cast<std::size_t>(far_chunk_start[chunks]);
  sizeTo(owner, forwarded), sizeTo(result, forwarded);
  sizeTo(near_slot, static_cast<std::size_t>(near_chunk_start[chunks]));
  sizeTo(near_owner, near_slot.size());
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    std::int32_t sink = 0;  // where the writes an entry does not take go
    std::uint8_t owner_sink = 0;
    std::int32_t e = far_chunk_start[c], m = near_chunk_start[c];
    for (std::size_t j = c * kChunkSize; j < chunkEnd(c); ++j)
      for (std::int32_t q = partner_start[j]; q < partner_start[j + 1]; ++q) {
        const std::int32_t k = partner_slot[q];
        const bool far = forwards(k);
        *(far ? &owner[static_cast<std::size_t>(e)] : &sink) = static_cast<std::int32_t>(j);
        *(far ? &sink : &near_slot[static_cast<std::size_t>(m)]) = k;
        *(far ? &owner_sink : &near_owner[static_cast<std::size_t>(m)]) = static_cast<std::uint8_t>(j - c * kChunkSize);
        e += far, m += !far;
      }
  }

  // The forwarded slots ascending, each with its entry: its second member's
  // first entry (found among its chunk's) and then its place among that
  // particle's partner slots.
  countAndSum(row, itself, copy_chunk_start);
  sizeTo(copy_slot, forwarded), sizeTo(copy_entry, forwarded);
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    std::int32_t sink = 0;
    std::int32_t at = copy_chunk_start[c];
    for (std::int32_t k = row[c * kChunkSize]; k < row[chunkEnd(c)]; ++k) {
      const bool far = forwards(k);
      *(far ? &copy_slot[static_cast<std::size_t>(at)] : &sink) = k;
      at += far;
    }
    for (std::int32_t a = copy_chunk_start[c]; a < copy_chunk_start[c + 1]; ++a) {
      const std::int32_t k = copy_slot[static_cast<std::size_t>(a)];
      const auto j = static_cast<std::size_t>(second[k]);
      const std::int32_t* o = owner.data();
      const std::size_t oc = j / kChunkSize;
      const std::int32_t* first_of_j =
          std::lower_bound(o + far_chunk_start[oc], o + far_chunk_start[oc + 1], static_cast<std::int32_t>(j));
      std::int32_t q = partner_start[j];
      while (partner_slot[q] != k) ++q;
      copy_entry[static_cast<std::size_t>(a)] = static_cast<std::int32_t>(first_of_j - o) + (q - partner_start[j]);
    }
  }
}

void ForwardedResults::copyFrom(const PairResult* results, std::int32_t from, std::int32_t to, std::size_t mask) {
  const std::int32_t* begin = copy_slot.data();
  const std::int32_t* end = begin + copy_slot.size();
  for (const std::int32_t* c = std::lower_bound(begin, end, from); c != end && *c < to; ++c)
    result[static_cast<std::size_t>(copy_entry[static_cast<std::size_t>(c - begin)])] =
        results[static_cast<std::size_t>(*c) & mask];
}

std::size_t ForwardedResults::bytes() const {
  return bytesOf(near_slot) + bytesOf(near_owner) + bytesOf(near_chunk_start) + bytesOf(far_chunk_start) +
         bytesOf(owner) + bytesOf(result) + bytesOf(copy_slot) + bytesOf(copy_entry) + bytesOf(copy_chunk_start);
}

}  // namespace dem
