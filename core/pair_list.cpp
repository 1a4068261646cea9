#include "pair_list.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>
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

namespace {

// Where a new slot's history comes from: its slot in the previous list
// (-1: none) and the sign it takes (-1 when the members swapped order).
struct PastSlot {
  std::int32_t slot = -1;
  double sign = 1.0;
};

// Writes slot k's history and last force: the past slot's, or zero. A pair
// whose members swapped order sees the relative displacement from the other
// side, so its history and its force change sign (n x f does not). The force
// is carried so that measurements between steps still see it after a refresh.
void carryOrClear(const PairList& previous, bool carries_force, std::size_t k, PastSlot past, PairList& out) {
  const bool found = past.slot >= 0;
  const std::size_t old_slot = found ? static_cast<std::size_t>(past.slot) : 0;
  for (std::size_t h = 0; h < out.history.size(); ++h)
    out.history[h][k] = found ? past.sign * previous.history[h][old_slot] : 0.0;
  PairResult& now = out.result[k];
  now = PairResult{};
  if (!found || !carries_force) return;
  const PairResult& was = previous.result[old_slot];
  for (int c = 0; c < 3; ++c) {
    now.force[c] = past.sign * was.force[c];
    now.arm[c] = was.arm[c];
  }
}

}  // namespace

void buildPairList(const ParticleStore& particles, const CandidateList& candidates, double gap, int history_size,
                   std::span<const std::int32_t> new_to_old, const PairList& previous, PairList& out,
                   PastResults past_results) {
  const std::size_t n = particles.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);
  const auto x = particles.pos(0), y = particles.pos(1), z = particles.pos(2), r = particles.radius();
  auto close = [&](std::size_t i, std::size_t k) {
    const std::size_t j = static_cast<std::size_t>(candidates.second[k]);
    const double dx = x[j] - x[i], dy = y[j] - y[i], dz = z[j] - z[i];
    const double reach = r[i] + r[j] + gap;
    return dx * dx + dy * dy + dz * dz < reach * reach;
  };
  const auto candidateRow = [&](std::size_t i) {
    return std::pair<std::size_t, std::size_t>(static_cast<std::size_t>(candidates.row_start[i]),
                                               static_cast<std::size_t>(candidates.row_start[i + 1]));
  };

  // Pass 1: which candidates are close, and how many in each row. Pass 2:
  // copy them, in order, each with its history. The verdicts are kept between
  // the passes: each reads a partner's position from wherever it lies in
  // memory. Both passes split the rows alike, so the thread that fills a
  // stretch of the arrays is the one that first touched its pages.
  const bool has_past = previous.size() > 0 && static_cast<int>(previous.history.size()) == history_size;
  const bool carries_force = previous.result.size() == previous.size() && past_results == PastResults::Current;
  // The same particle order (a refresh, or a search that kept the order): old
  // and new rows are both ascending in the second member, so one merge per
  // row finds the slots.
  const bool same_order = has_past && new_to_old.empty() && previous.row_start.size() == n + 1;
  FillLaterVector<std::uint8_t> is_close(candidates.size());
  out.row_start.resize(n + 1);
  out.row_start[0] = 0;
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    const std::size_t row = static_cast<std::size_t>(i);
    std::int32_t count = 0;
    std::size_t old_slot = same_order ? static_cast<std::size_t>(previous.row_start[row]) : 0;
    const std::size_t old_end = same_order && carries_force ? static_cast<std::size_t>(previous.row_start[row + 1]) : 0;
    const auto [begin, end] = candidateRow(row);
    for (std::size_t k = begin; k < end; ++k) {
      // In the same order, a pair that carries a force stays, however far
      // apart its members are now: in a wave of steps (step_wave.h) a
      // particle may yet gather it.
      const std::int32_t j = candidates.second[k];
      while (old_slot < old_end && previous.second[old_slot] < j) ++old_slot;
      const bool carries = old_slot < old_end && previous.second[old_slot] == j && previous.carriesForce(old_slot);
      const bool c = carries || close(row, k);
      is_close[k] = c;
      count += c ? 1 : 0;
    }
    out.row_start[row + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  const std::size_t pairs = static_cast<std::size_t>(out.row_start[n]);
  const std::size_t room = pairs + pairs / kSlotRoomDivisor + kSlotRoomMinimum;
  out.first.reserve(room), out.second.reserve(room), out.result.reserve(room), out.partner_slot.reserve(room);
  out.first.resize(pairs);
  out.second.resize(pairs);
  out.result.resize(pairs);
  out.history.resize(static_cast<std::size_t>(history_size));
  for (auto& column : out.history) column.reserve(room), column.resize(pairs);

#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    const std::size_t row = static_cast<std::size_t>(i);
    std::size_t slot = static_cast<std::size_t>(out.row_start[row]);
    std::size_t old_slot = same_order ? static_cast<std::size_t>(previous.row_start[row]) : 0;
    const std::size_t old_end = same_order ? static_cast<std::size_t>(previous.row_start[row + 1]) : 0;
    const auto [begin, end] = candidateRow(row);
    for (std::size_t k = begin; k < end; ++k) {
      if (!is_close[k]) continue;
      const std::int32_t j = candidates.second[k];
      out.first[slot] = static_cast<std::int32_t>(i);
      out.second[slot] = j;
      PastSlot past;
      if (same_order) {
        while (old_slot < old_end && previous.second[old_slot] < j) ++old_slot;
        if (old_slot < old_end && previous.second[old_slot] == j) past.slot = static_cast<std::int32_t>(old_slot);
      } else if (has_past) {
        // Renumbered (a rebuild): look the pair up by its old indices.
        const std::int32_t oa = new_to_old.empty() ? static_cast<std::int32_t>(i) : new_to_old[row];
        const std::int32_t ob = new_to_old.empty() ? j : new_to_old[static_cast<std::size_t>(j)];
        if (oa >= 0 && ob >= 0) past = {findSlot(previous, std::min(oa, ob), std::max(oa, ob)), oa < ob ? 1.0 : -1.0};
      }
      carryOrClear(previous, carries_force, slot, past, out);
      ++slot;
    }
  }

  transposePairList(out);
}

void transposePairList(PairList& out) {
  // Serial, as it scatters; its arrays' pages are first touched in parallel.
  // partner_start[j + 1] counts j's slots, then holds where the next of them
  // goes, and ends as j's end.
  const std::size_t n = out.row_start.size() - 1, pairs = out.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);
  out.partner_start.resize(n + 1);
  out.partner_slot.resize(pairs);
#pragma omp parallel
  {
#pragma omp for schedule(static) nowait
    for (std::ptrdiff_t i = 0; i <= nn; ++i) out.partner_start[static_cast<std::size_t>(i)] = 0;
#pragma omp for schedule(static) nowait
    for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(pairs); ++k)
      out.partner_slot[static_cast<std::size_t>(k)] = 0;
  }
  for (std::size_t k = 0; k < pairs; ++k) ++out.partner_start[static_cast<std::size_t>(out.second[k]) + 1];
  std::int32_t next = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const std::int32_t count = out.partner_start[j + 1];
    out.partner_start[j + 1] = next;
    next += count;
  }
  for (std::size_t k = 0; k < pairs; ++k)
    out.partner_slot[static_cast<std::size_t>(out.partner_start[static_cast<std::size_t>(out.second[k]) + 1]++)] =
        static_cast<std::int32_t>(k);
}

}  // namespace dem
