#include "pair_list.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace dem {

namespace {

// Visits every j > i within interaction reach of particle i, in no particular order.
template <class Visit>
void forEachCloseNeighbour(const ParticleStore& p, const CellGrid& grid, double skin, std::size_t i, Visit&& visit) {
  const auto x = p.pos(0);
  const auto y = p.pos(1);
  const auto z = p.pos(2);
  const auto r = p.radius();
  std::array<std::uint32_t, 27> buckets;
  const int nb = grid.neighbourBuckets(x[i], y[i], z[i], buckets);
  for (int b = 0; b < nb; ++b) {
    const std::int32_t end = grid.bucketEnd(buckets[static_cast<std::size_t>(b)]);
    for (std::int32_t s = grid.bucketStart(buckets[static_cast<std::size_t>(b)]); s < end; ++s) {
      const std::size_t j = static_cast<std::size_t>(grid.particleAt(s));
      if (j <= i) continue;
      const double dx = x[j] - x[i], dy = y[j] - y[i], dz = z[j] - z[i];
      const double reach = r[i] + r[j] + skin;
      if (dx * dx + dy * dy + dz * dz < reach * reach) visit(static_cast<std::int32_t>(j));
    }
  }
}

// Index of the slot holding (lo, hi) in list, or -1.
std::int32_t findSlot(const PairList& list, std::int32_t lo, std::int32_t hi) {
  if (static_cast<std::size_t>(lo) + 1 >= list.row_start.size()) return -1;
  const auto begin = list.second.begin() + list.row_start[static_cast<std::size_t>(lo)];
  const auto end = list.second.begin() + list.row_start[static_cast<std::size_t>(lo) + 1];
  const auto it = std::lower_bound(begin, end, hi);
  return (it != end && *it == hi) ? static_cast<std::int32_t>(it - list.second.begin()) : -1;
}

}  // namespace

void buildCandidateList(const ParticleStore& particles, const CellGrid& grid, double skin, CandidateList& out) {
  const std::size_t n = particles.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);

  // Pass 1: count each particle's row. Pass 2: fill it, sorted.
  out.row_start.assign(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t count = 0;
    forEachCloseNeighbour(particles, grid, skin, static_cast<std::size_t>(i), [&](std::int32_t) { ++count; });
    out.row_start[static_cast<std::size_t>(i) + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  const std::size_t pairs = static_cast<std::size_t>(out.row_start[n]);
  out.second.resize(pairs);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t slot = out.row_start[static_cast<std::size_t>(i)];
    const std::int32_t begin = slot;
    forEachCloseNeighbour(particles, grid, skin, static_cast<std::size_t>(i),
                          [&](std::int32_t j) { out.second[static_cast<std::size_t>(slot++)] = j; });
    std::sort(out.second.begin() + begin, out.second.begin() + slot);
  }
}

void buildPairList(const ParticleStore& particles, const CandidateList& candidates, double gap, int history_size,
                   std::span<const std::int32_t> new_to_old, const PairList& previous, PairList& out) {
  const std::size_t n = particles.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);
  const auto x = particles.pos(0), y = particles.pos(1), z = particles.pos(2), r = particles.radius();
  auto close = [&](std::size_t i, std::size_t k) {
    const std::size_t j = static_cast<std::size_t>(candidates.second[k]);
    const double dx = x[j] - x[i], dy = y[j] - y[i], dz = z[j] - z[i];
    const double reach = r[i] + r[j] + gap;
    return dx * dx + dy * dy + dz * dz < reach * reach;
  };

  // Pass 1: which candidates are close, and how many in each row. Pass 2:
  // copy them, in order. The verdicts are kept between the passes: each reads
  // a partner's position from wherever it lies in memory.
  const std::size_t candidate_count = candidates.size();
  std::vector<std::uint8_t> is_close(candidate_count);
  out.row_start.assign(n + 1, 0);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t count = 0;
    for (std::int32_t k = candidates.row_start[static_cast<std::size_t>(i)];
         k < candidates.row_start[static_cast<std::size_t>(i) + 1]; ++k) {
      const bool c = close(static_cast<std::size_t>(i), static_cast<std::size_t>(k));
      is_close[static_cast<std::size_t>(k)] = c;
      count += c ? 1 : 0;
    }
    out.row_start[static_cast<std::size_t>(i) + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  const std::size_t pairs = static_cast<std::size_t>(out.row_start[n]);
  out.first.resize(pairs);
  out.second.resize(pairs);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::size_t slot = static_cast<std::size_t>(out.row_start[static_cast<std::size_t>(i)]);
    for (std::int32_t k = candidates.row_start[static_cast<std::size_t>(i)];
         k < candidates.row_start[static_cast<std::size_t>(i) + 1]; ++k) {
      if (!is_close[static_cast<std::size_t>(k)]) continue;
      out.first[slot] = static_cast<std::int32_t>(i);
      out.second[slot++] = candidates.second[static_cast<std::size_t>(k)];
    }
  }

  // Carry the history and the last force over. A pair whose members swapped
  // order sees the relative displacement from the other side, so its history
  // and its force change sign (n x f does not). The force is carried so that
  // measurements between steps still see it after a refresh.
  out.result.assign(pairs, PairResult{});
  out.history.assign(static_cast<std::size_t>(history_size), AlignedVector<double>(pairs, 0.0));
  const bool has_past = previous.size() > 0 && static_cast<int>(previous.history.size()) == history_size;
  const bool carries_force = previous.result.size() == previous.size();
  const auto carry = [&](std::size_t k, std::size_t old_slot, double sign) {
    for (int h = 0; h < history_size; ++h)
      out.history[static_cast<std::size_t>(h)][k] = sign * previous.history[static_cast<std::size_t>(h)][old_slot];
    if (!carries_force) return;
    const PairResult& was = previous.result[old_slot];
    PairResult& now = out.result[k];
    for (int c = 0; c < 3; ++c) {
      now.force[c] = sign * was.force[c];
      now.arm[c] = was.arm[c];
    }
  };
  if (has_past && new_to_old.empty() && previous.row_start.size() == n + 1) {
    // The same particle order (a refresh): old and new rows are both
    // ascending in the second member, so one merge per row finds the slots.
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t i = 0; i < nn; ++i) {
      std::size_t old_slot = static_cast<std::size_t>(previous.row_start[static_cast<std::size_t>(i)]);
      const std::size_t old_end = static_cast<std::size_t>(previous.row_start[static_cast<std::size_t>(i) + 1]);
      for (std::size_t k = static_cast<std::size_t>(out.row_start[static_cast<std::size_t>(i)]);
           k < static_cast<std::size_t>(out.row_start[static_cast<std::size_t>(i) + 1]); ++k) {
        while (old_slot < old_end && previous.second[old_slot] < out.second[k]) ++old_slot;
        if (old_slot < old_end && previous.second[old_slot] == out.second[k]) carry(k, old_slot, 1.0);
      }
    }
  } else if (has_past) {
    const std::ptrdiff_t np = static_cast<std::ptrdiff_t>(pairs);
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t k = 0; k < np; ++k) {
      const std::int32_t a = out.first[static_cast<std::size_t>(k)];
      const std::int32_t b = out.second[static_cast<std::size_t>(k)];
      const std::int32_t oa = new_to_old.empty() ? a : new_to_old[static_cast<std::size_t>(a)];
      const std::int32_t ob = new_to_old.empty() ? b : new_to_old[static_cast<std::size_t>(b)];
      if (oa < 0 || ob < 0) continue;
      const std::int32_t old_slot = findSlot(previous, std::min(oa, ob), std::max(oa, ob));
      if (old_slot < 0) continue;
      carry(static_cast<std::size_t>(k), static_cast<std::size_t>(old_slot), oa < ob ? 1.0 : -1.0);
    }
  }

  // The transpose: for each particle, the slots where it is the second member,
  // ascending, so the gather order is fixed.
  out.partner_start.assign(n + 1, 0);
  for (std::size_t k = 0; k < pairs; ++k) ++out.partner_start[static_cast<std::size_t>(out.second[k]) + 1];
  for (std::size_t i = 0; i < n; ++i) out.partner_start[i + 1] += out.partner_start[i];
  out.partner_slot.resize(pairs);
  AlignedVector<std::int32_t> fill(out.partner_start.begin(), out.partner_start.end() - 1);
  for (std::size_t k = 0; k < pairs; ++k)
    out.partner_slot[static_cast<std::size_t>(fill[static_cast<std::size_t>(out.second[k])]++)] =
        static_cast<std::int32_t>(k);
}

}  // namespace dem
