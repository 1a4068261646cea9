// The particle pass's flat segmented sum of a block's slots (slot_sums.h)
// against SlotView::accumulate, particle by particle, bit for bit; both
// reading the slots of earlier threads from their handed copies
// (handed_results.h); the segmented sum reading far slots from their
// forwarded copies (forwarded_results.h).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <set>

#include "forwarded_results.h"
#include "handed_results.h"
#include "pair_list.h"
#include "slot_sums.h"

using namespace dem;

namespace {

// A force list of random pairs over n particles, rows of 0 to 7 slots, and
// slot values over six orders of magnitude with both signs, so that any
// change in the order of a sum changes its bits.
// A list of n particles whose row i holds the pairs (i, rows[i][q]), each row
// ascending (rows past rows.size() empty), with its partner slots.
PairList listOfRows(std::size_t n, const std::vector<std::vector<std::int32_t>>& rows) {
  PairList list;
  for (std::size_t i = 0; i < n; ++i) {
    list.row_start.push_back(static_cast<std::int32_t>(list.first.size()));
    if (i >= rows.size()) continue;
    for (std::int32_t j : rows[i]) {
      list.first.push_back(static_cast<std::int32_t>(i));
      list.second.push_back(j);
    }
  }
  list.row_start.push_back(static_cast<std::int32_t>(list.first.size()));
  // Partner slots grouped by second member, ascending (as buildPairList).
  list.partner_start.assign(n + 1, 0);
  for (std::int32_t j : list.second) ++list.partner_start[static_cast<std::size_t>(j) + 1];
  for (std::size_t i = 0; i < n; ++i) list.partner_start[i + 1] += list.partner_start[i];
  list.partner_slot.resize(list.size());
  std::vector<std::int32_t> fill(list.partner_start.begin(), list.partner_start.end() - 1);
  for (std::size_t k = 0; k < list.size(); ++k)
    list.partner_slot[static_cast<std::size_t>(fill[static_cast<std::size_t>(list.second[k])]++)] =
        static_cast<std::int32_t>(k);
  list.result.resize(list.size());
  return list;
}

PairList randomPairList(std::size_t n, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> row_length(0, 7);
  std::uniform_int_distribution<std::size_t> reach(1, 300);
  std::vector<std::vector<std::int32_t>> rows(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    std::vector<std::int32_t>& row = rows[i];
    const int length = row_length(rng);
    for (int q = 0; q < length; ++q) row.push_back(static_cast<std::int32_t>(std::min(n - 1, i + reach(rng))));
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
  }
  PairList list = listOfRows(n, rows);
  std::uniform_real_distribution<double> exponent(-3.0, 3.0), sign(-1.0, 1.0);
  for (PairResult& r : list.result) {
    for (double& x : r.force) x = std::copysign(std::pow(10.0, exponent(rng)), sign(rng));
    for (double& x : r.arm) x = std::copysign(std::pow(10.0, exponent(rng)), sign(rng));
  }
  return list;
}

}  // namespace

// Also while asking for the partner slots ahead (kPartnerPrefetchDistance),
// which must change no bit and, at the list's end, read nothing beyond it
// (the sanitizer build would tell).
TEST(SlotSums, EachParticleOfABlockGetsTheBitsOfItsOwnAccumulation) {
  std::mt19937_64 rng(7);
  const std::size_t n = 1000;  // 7 whole blocks and a partial one
  const PairList list = randomPairList(n, rng);
  const SlotView view = list.slots();
  std::size_t checked_rows = 0;
  for (const std::size_t partner_entries : {std::size_t{0}, list.partner_slot.size()})
    for (std::size_t begin = 0; begin < n; begin += kSlotSumBlock) {
      const std::size_t end = std::min(n, begin + kSlotSumBlock);
      BlockSlotSums sums;
      for (std::size_t i = begin; i < end; ++i) {
        double* s = sums.sum(i - begin);
        const double start[8] = {0.5 * static_cast<double>(i), -3.0, 1e-7, 0.0, 0.0, 0.0, 0.0, 0.0};
        std::memcpy(s, start, sizeof start);
      }
      sumSlotsOfBlock(view, begin, end, sums, partner_entries);
      for (std::size_t i = begin; i < end; ++i) {
        double f[3] = {0.5 * static_cast<double>(i), -3.0, 1e-7}, a[3] = {0.0, 0.0, 0.0};
        view.accumulate(i, f, a);
        const double* s = sums.sum(i - begin);
        for (int c = 0; c < 3; ++c) {
          EXPECT_EQ(std::memcmp(&s[c], &f[c], sizeof(double)), 0)
              << "particle " << i << " force " << c << ", partner entries " << partner_entries;
          EXPECT_EQ(std::memcmp(&s[3 + c], &a[c], sizeof(double)), 0)
              << "particle " << i << " arm " << c << ", partner entries " << partner_entries;
        }
        checked_rows += list.row_start[i + 1] > list.row_start[i] && list.partner_start[i + 1] > list.partner_start[i];
      }
    }
  EXPECT_GT(checked_rows, n);  // most particles have slots of both kinds, counted twice
}

namespace {
constexpr std::size_t kRangeBegin = 400, kRangeEnd = 700;  // a gathering thread's particles

bool sameBits(const double* a, const double* b, std::size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }
}  // namespace

// The handed slots of a range: the partner slots of its particles that lie in
// rows before the range, particle by particle, each particle's ascending.
TEST(HandedResults, AreTheEarlierRowsSlotsOfARangeInGatherOrder) {
  std::mt19937_64 rng(11);
  const PairList list = randomPairList(1000, rng);
  const SlotView view = list.slots();
  std::vector<std::int32_t> expected;
  for (std::size_t j = kRangeBegin; j < kRangeEnd; ++j)
    for (std::int32_t q = list.partner_start[j]; q < list.partner_start[j + 1]; ++q)
      if (static_cast<std::size_t>(list.first[static_cast<std::size_t>(list.partner_slot[q])]) < kRangeBegin)
        expected.push_back(list.partner_slot[q]);
  ASSERT_GT(expected.size(), 100u);  // pairs reach up to 300 particles: many cross the range's start
  HandedResults handed;
  handed.find(view, list.serial, kRangeBegin, kRangeEnd);
  EXPECT_EQ(std::vector<std::int32_t>(handed.slot.begin(), handed.slot.end()), expected);
  EXPECT_EQ(handed.below, list.row_start[kRangeBegin]);
  EXPECT_TRUE(handed.foundFor(list.serial, kRangeBegin, kRangeEnd));
  EXPECT_FALSE(handed.foundFor(list.serial, kRangeBegin + 1, kRangeEnd));
  EXPECT_FALSE(handed.foundFor(list.serial + 1, kRangeBegin, kRangeEnd));

  // Two earlier threads hand over the results of their own rows: each copies
  // only those, bit for bit.
  const std::int32_t middle = list.row_start[200];
  for (PairResult& r : handed.result) r = PairResult{{NAN, NAN, NAN}, {NAN, NAN, NAN}};
  handed.copyFrom(list.result.data(), 0, middle);
  for (std::size_t c = 0; c < handed.slot.size(); ++c) {
    const std::int32_t k = handed.slot[c];
    EXPECT_EQ(sameBits(handed.result[c].force, list.result[static_cast<std::size_t>(k)].force, 6), k < middle) << c;
  }
  handed.copyFrom(list.result.data(), middle, handed.below);
  for (std::size_t c = 0; c < handed.slot.size(); ++c)
    EXPECT_TRUE(sameBits(handed.result[c].force, list.result[static_cast<std::size_t>(handed.slot[c])].force, 6)) << c;
}

// Both sums of the gather, reading the handed slots from their copies, give
// the bits of reading them where they lie; they do not read them there (the
// list's own copies are spoilt first), and they use up every copy.
TEST(HandedResults, TheGatherSumsTheCopiesWithTheBitsOfTheSlots) {
  std::mt19937_64 rng(13);
  PairList list = randomPairList(1000, rng);
  const PairList untouched = list;
  HandedResults handed;
  handed.find(list.slots(), list.serial, kRangeBegin, kRangeEnd);
  handed.copyFrom(list.result.data(), 0, handed.below);
  for (const std::int32_t k : handed.slot) list.result[static_cast<std::size_t>(k)].force[0] = NAN;
  const SlotView plain = untouched.slots();
  SlotView from_copies = list.slots();
  const PairResult* next = handed.result.data();
  from_copies.handed_below = handed.below, from_copies.handed_next = &next;
  for (bool segmented : {false, true}) {
    next = handed.result.data();
    for (std::size_t begin = kRangeBegin; begin < kRangeEnd; begin += kSlotSumBlock) {
      const std::size_t end = std::min(kRangeEnd, begin + kSlotSumBlock);
      BlockSlotSums sums, expected;
      for (std::size_t m = 0; m < end - begin; ++m) {
        const double start[8] = {1.0, -2.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0};
        std::memcpy(sums.sum(m), start, sizeof start), std::memcpy(expected.sum(m), start, sizeof start);
      }
      if (segmented) {
        sumSlotsOfBlock(from_copies, begin, end, sums);
        sumSlotsOfBlock(plain, begin, end, expected);
      } else {
        for (std::size_t i = begin; i < end; ++i) {
          double *s = sums.sum(i - begin), *x = expected.sum(i - begin);
          from_copies.accumulate(i, s, s + 3);
          plain.accumulate(i, x, x + 3);
        }
      }
      for (std::size_t m = 0; m < end - begin; ++m)
        EXPECT_TRUE(sameBits(sums.sum(m), expected.sum(m), 6)) << (segmented ? "segmented, " : "row by row, ") << m;
    }
    EXPECT_EQ(next, handed.result.data() + handed.result.size()) << (segmented ? "segmented" : "row by row");
  }
}

namespace {
// The partner slots of particle j whose members lie more than g apart, ascending.
std::vector<std::int32_t> farPartnerSlots(const PairList& list, std::size_t j, std::size_t g) {
  std::vector<std::int32_t> far;
  for (std::int32_t q = list.partner_start[j]; q < list.partner_start[j + 1]; ++q) {
    const std::int32_t k = list.partner_slot[static_cast<std::size_t>(q)];
    if (j - static_cast<std::size_t>(list.first[static_cast<std::size_t>(k)]) > g) far.push_back(k);
  }
  return far;
}
}  // namespace

// The forwarded entries (forwarded_results.h): each particle's partner slots
// whose members lie more than the distance apart, first among its entries,
// in gather order chunk by chunk; the others kept in order; the copy map the
// forwarded slots ascending, each to its own entry.
TEST(ForwardedResults, AreThePartnerSlotsWhoseMembersLieFartherApartThanTheDistance) {
  std::mt19937_64 rng(11);
  const std::size_t n = 1000, g = 150;  // reaches up to 300: about half the slots beyond g
  PairList list = randomPairList(n, rng);
  ForwardedResults fw;
  fw.find(list, n, g);
  ASSERT_TRUE(fw.foundFor(list.serial, n, g));
  EXPECT_FALSE(fw.foundFor(list.serial, n, g + 1));
  std::vector<std::int32_t> far_in_gather_order;
  std::size_t near_seen = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const std::vector<std::int32_t> far = farPartnerSlots(list, j, g);
    const std::size_t entries = static_cast<std::size_t>(list.partner_start[j + 1] - list.partner_start[j]);
    // The far ones are the first of j's entries; the rest follow in near_slot.
    for (std::size_t m = 0; m < far.size(); ++m)
      EXPECT_EQ(list.partner_slot[static_cast<std::size_t>(list.partner_start[j]) + m], far[m]) << j;
    for (std::size_t m = far.size(); m < entries; ++m) {
      EXPECT_EQ(fw.near_owner[near_seen], j % kChunkSize) << j;
      EXPECT_EQ(fw.near_slot[near_seen++], list.partner_slot[static_cast<std::size_t>(list.partner_start[j]) + m]);
    }
    far_in_gather_order.insert(far_in_gather_order.end(), far.begin(), far.end());
  }
  ASSERT_GT(far_in_gather_order.size(), list.size() / 4);
  ASSERT_LT(far_in_gather_order.size(), list.size());
  EXPECT_EQ(near_seen, fw.near_slot.size());
  ASSERT_EQ(fw.owner.size(), far_in_gather_order.size());
  for (std::size_t e = 0; e < fw.owner.size(); ++e)
    EXPECT_EQ(fw.owner[e], list.second[static_cast<std::size_t>(far_in_gather_order[e])]) << e;
  // Chunk by chunk: the chunk's particles' entries, of both kinds.
  ASSERT_EQ(fw.far_chunk_start.size(), chunkCount(n) + 1);
  ASSERT_EQ(fw.near_chunk_start.size(), chunkCount(n) + 1);
  for (std::size_t c = 0; c <= chunkCount(n); ++c) {
    const std::size_t j = std::min(n, c * kChunkSize);
    const auto far_before = static_cast<std::int32_t>(
        std::lower_bound(fw.owner.begin(), fw.owner.end(), static_cast<std::int32_t>(j)) - fw.owner.begin());
    EXPECT_EQ(fw.far_chunk_start[c], far_before) << c;
    EXPECT_EQ(fw.near_chunk_start[c] + far_before, list.partner_start[j]) << c;
  }
  // The same arrays on 1 and 4 threads.
  const int threads = omp_get_max_threads();
  ForwardedResults alone, four;
  omp_set_num_threads(1);
  alone.find(list, n, g);
  omp_set_num_threads(4);
  four.find(list, n, g);
  omp_set_num_threads(threads);
  for (const ForwardedResults* other : {&alone, &four}) {
    EXPECT_EQ(other->owner, fw.owner);
    EXPECT_EQ(other->near_slot, fw.near_slot);
    EXPECT_EQ(other->near_owner, fw.near_owner);
    EXPECT_EQ(other->near_chunk_start, fw.near_chunk_start);
    EXPECT_EQ(other->far_chunk_start, fw.far_chunk_start);
    EXPECT_EQ(other->copy_slot, fw.copy_slot);
    EXPECT_EQ(other->copy_entry, fw.copy_entry);
  }
  // Copied in pieces of rows, as the pair pass computes them.
  for (std::size_t i = 0; i < n; i += 37)
    fw.copyFrom(list.result.data(), list.row_start[i], list.row_start[std::min(n, i + 37)]);
  EXPECT_TRUE(std::is_sorted(fw.copy_slot.begin(), fw.copy_slot.end()));
  for (std::size_t e = 0; e < fw.owner.size(); ++e)
    EXPECT_TRUE(sameBits(fw.result[e].force, list.result[static_cast<std::size_t>(far_in_gather_order[e])].force, 6))
        << e;
}

// The segmented sum reading the forwarded copies gives each particle the bits
// of its own accumulation over the slots, and reads the copies, not the far
// slots (a poisoned copy shows in its particle's sum).
TEST(SlotSums, ForwardedCopiesGiveTheBitsOfTheSlots) {
  std::mt19937_64 rng(13);
  const std::size_t n = 1000, g = 150;
  const PairList list = randomPairList(n, rng);
  ForwardedResults fw;
  fw.find(list, n, g);
  fw.copyFrom(list.result.data(), 0, static_cast<std::int32_t>(list.size()));
  const ForwardedEntries entries = fw.view();
  SlotView forwarded = list.slots();
  forwarded.forwarded = &entries;
  const SlotView plain = list.slots();
  const auto sumChunk = [&](std::size_t begin, std::size_t end, BlockSlotSums& sums) {
    for (std::size_t m = 0; m < end - begin; ++m) {
      const double start[8] = {1.0, -2.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0};
      std::memcpy(sums.sum(m), start, sizeof start);
    }
    sumSlotsOfBlock(forwarded, begin, end, sums);
  };
  for (std::size_t begin = 0; begin < n; begin += kChunkSize) {
    const std::size_t end = std::min(n, begin + kChunkSize);
    BlockSlotSums sums;
    sumChunk(begin, end, sums);
    for (std::size_t i = begin; i < end; ++i) {
      double f[3] = {1.0, -2.0, 0.25}, a[3] = {0.0, 0.0, 0.0};
      plain.accumulate(i, f, a);
      EXPECT_TRUE(sameBits(sums.sum(i - begin), f, 3)) << "particle " << i;
      EXPECT_TRUE(sameBits(sums.sum(i - begin) + 3, a, 3)) << "particle " << i;
    }
  }
  ASSERT_FALSE(fw.owner.empty());
  const std::size_t last = fw.owner.size() - 1, owner = static_cast<std::size_t>(fw.owner[last]);
  fw.result[last].force[1] = NAN;
  BlockSlotSums sums;
  const std::size_t begin = owner / kChunkSize * kChunkSize;
  sumChunk(begin, std::min(n, begin + kChunkSize), sums);
  EXPECT_TRUE(std::isnan(sums.sum(owner - begin)[1])) << "particle " << owner << " should have read its copy";
  EXPECT_FALSE(std::isnan(sums.sum(owner - begin)[0]));
}

// The edges: fewer particles than a chunk, a distance no pair reaches, no
// particles at all, and a second list found in the arrays of a first.
TEST(ForwardedResults, HandleOneShortChunkNoFarPairsNoParticlesAndANewList) {
  std::mt19937_64 rng(17);
  const PairList small = randomPairList(100, rng);  // reaches up to 99: the whole store
  ForwardedResults fw;
  fw.find(small, 100, 40);
  ASSERT_EQ(fw.far_chunk_start.size(), 2u);
  EXPECT_GT(fw.owner.size(), 0u);
  EXPECT_EQ(static_cast<std::size_t>(fw.far_chunk_start[1]), fw.owner.size());
  EXPECT_EQ(fw.near_chunk_start[1] + fw.far_chunk_start[1], small.partner_start[100]);
  fw.find(small, 100, 100);  // no two particles lie more than 99 apart
  EXPECT_TRUE(fw.owner.empty());
  EXPECT_TRUE(fw.copy_slot.empty());
  EXPECT_EQ(fw.near_slot.size(), small.size());
  fw.find(PairList{}, 0, 16);
  EXPECT_TRUE(fw.owner.empty() && fw.near_slot.empty());
  EXPECT_EQ(fw.far_chunk_start, (AlignedVector<std::int32_t>{0}));
  // A larger list after those: the same arrays as found afresh.
  const PairList large = randomPairList(1000, rng);
  fw.find(large, 1000, 150);
  ForwardedResults fresh;
  fresh.find(large, 1000, 150);
  EXPECT_EQ(fw.owner, fresh.owner);
  EXPECT_EQ(fw.near_slot, fresh.near_slot);
  EXPECT_EQ(fw.near_chunk_start, fresh.near_chunk_start);
  EXPECT_EQ(fw.copy_entry, fresh.copy_entry);
}

// With a ring (result_rings.h) the entries forwarded are also those whose
// slot lies more than `ring` slots below row_start[j + reach] for their
// particle j, which are again the first of its entries; ring_fits says
// whether every row's first slot lies within the ring of the rows `reach` past it.
TEST(ForwardedResults, WithARingAlsoForwardTheSlotsTheRingCouldHaveOverwritten) {
  std::mt19937_64 rng(19);
  const std::size_t n = 1000, g = 150, ring = 512, reach = 64;
  const PairList list = randomPairList(n, rng);
  const auto reachOf = [&](std::size_t j) { return list.row_start[std::min(n, j + reach)]; };
  ForwardedResults fw;
  fw.find(list, n, g, ring, reach);
  EXPECT_TRUE(fw.foundFor(list.serial, n, g, ring, reach));
  EXPECT_FALSE(fw.foundFor(list.serial, n, g));
  std::vector<std::int32_t> expected_owner;
  std::size_t by_ring_alone = 0, longest = 0;
  for (std::size_t j = 0; j < n; ++j) {
    longest = std::max(longest, static_cast<std::size_t>(reachOf(j) - list.row_start[j]));
    bool near_seen = false;
    for (std::int32_t q = list.partner_start[j]; q < list.partner_start[j + 1]; ++q) {
      const std::int32_t k = list.partner_slot[static_cast<std::size_t>(q)];
      const bool apart = j - static_cast<std::size_t>(list.first[static_cast<std::size_t>(k)]) > g;
      const bool past_ring = static_cast<std::size_t>(reachOf(j) - k) > ring;
      const bool forwarded = apart || past_ring;
      EXPECT_FALSE(forwarded && near_seen) << "particle " << j << ": forwarded entries come first";
      near_seen = near_seen || !forwarded;
      if (forwarded) expected_owner.push_back(static_cast<std::int32_t>(j));
      by_ring_alone += past_ring && !apart;
    }
  }
  EXPECT_GT(by_ring_alone, 0u) << "the ring should forward slots the distance does not";
  EXPECT_EQ(fw.owner, (AlignedVector<std::int32_t>(expected_owner.begin(), expected_owner.end())));
  EXPECT_EQ(fw.near_slot.size() + fw.owner.size(), list.size());
  EXPECT_EQ(fw.ring_fits, longest <= ring) << "longest " << longest;
  fw.find(list, n, g, 64, reach);  // 64 rows of up to 7 slots: some do not fit
  EXPECT_FALSE(fw.ring_fits);
  fw.find(list, n, g);
  EXPECT_FALSE(fw.ring_fits) << "no ring";
}

// The rings' bound at its edge, on a list of one slot a row, slot i the pair
// (i, i + d) with d = 64, 65, 66 in turn: with a pair pass 64 rows past the
// gathering particle, slot i + 128 is the newest written when i + d gathers
// at d = 64, so a ring of 128 slots still holds slot i (not forwarded); at 65
// and 66 the ring has overwritten it (forwarded). A ring of 64 slots holds the
// 64 own rows' slots; one of 32 does not.
TEST(ForwardedResults, TheRingsBoundForwardsASlotJustWhenTheRingHasOverwrittenIt) {
  const std::size_t n = 400, rows_with_pairs = 200, ring = 128, reach = 64;
  std::vector<std::vector<std::int32_t>> rows(rows_with_pairs);
  for (std::size_t i = 0; i < rows_with_pairs; ++i) rows[i] = {static_cast<std::int32_t>(i + 64 + i % 3)};
  const PairList list = listOfRows(n, rows);
  ForwardedResults fw;
  fw.find(list, n, n, ring, reach);  // the distance forwards nothing
  const std::set<std::int32_t> forwarded(fw.copy_slot.begin(), fw.copy_slot.end());
  for (std::int32_t k = 0; k < 60; ++k)  // slots whose gather lies 64 rows before the last row with a pair
    EXPECT_EQ(forwarded.count(k), k % 3 == 0 ? 0u : 1u) << "slot " << k;
  EXPECT_TRUE(fw.ring_fits);
  fw.find(list, n, n, 64, reach);
  EXPECT_TRUE(fw.ring_fits) << "64 own slots in a ring of 64";
  fw.find(list, n, n, 32, reach);
  EXPECT_FALSE(fw.ring_fits) << "64 own slots in a ring of 32";
}

// The segmented sum reading own and near slots from a ring (slot k at
// ring[k & mask]) and, for chunks that may, the slots below list_slot_end from the
// list: the bits of each particle's own accumulation over the slots, and
// nothing read from where a slot is not (everything else in the ring, and the
// list's slots at list_slot_end and above, poisoned).
TEST(SlotSums, ARingAndTheEarlierThreadsSlotsInTheListGiveTheBitsOfTheSlots) {
  std::mt19937_64 rng(23);
  const std::size_t n = 1000, g = 150, ring_slots = 2048;  // a chunk reads rows within 278: no two of its slots alias
  const PairList list = randomPairList(n, rng);
  ForwardedResults fw;
  fw.find(list, n, g);
  fw.copyFrom(list.result.data(), 0, static_cast<std::int32_t>(list.size()));
  const ForwardedEntries entries = fw.view();
  // A thread whose range begins at particle 384: slots below its first row lie in the list.
  const std::size_t range_begin = 384;
  PairList poisoned = list;
  for (std::size_t k = static_cast<std::size_t>(list.row_start[range_begin]); k < list.size(); ++k)
    poisoned.result[k].force[0] = poisoned.result[k].arm[2] = NAN;
  AlignedVector<PairResult> ring(ring_slots);
  SlotView v = poisoned.slots();
  v.forwarded = &entries;
  v.ring = ring.data(), v.ring_mask = ring_slots - 1;
  v.list_slot_end = list.row_start[range_begin], v.list_reader_end = range_begin + g;
  const SlotView plain = list.slots();
  std::size_t list_reads = 0;
  for (std::size_t begin = range_begin; begin < n; begin += kChunkSize) {
    const std::size_t end = std::min(n, begin + kChunkSize);
    PairResult nan_result;
    std::fill(std::begin(nan_result.force), std::end(nan_result.force), NAN);
    std::fill(std::begin(nan_result.arm), std::end(nan_result.arm), NAN);
    std::fill(ring.begin(), ring.end(), nan_result);
    // What the chunk reads from the ring: its own slots and its near slots at list_slot_end and above.
    for (std::int32_t k = list.row_start[begin]; k < list.row_start[end]; ++k)
      ring[static_cast<std::size_t>(k) & v.ring_mask] = list.result[static_cast<std::size_t>(k)];
    const std::size_t chunk = begin / kChunkSize;
    for (std::int32_t q = fw.near_chunk_start[chunk]; q < fw.near_chunk_start[chunk + 1]; ++q) {
      const std::int32_t k = fw.near_slot[static_cast<std::size_t>(q)];
      if (k >= v.list_slot_end)
        ring[static_cast<std::size_t>(k) & v.ring_mask] = list.result[static_cast<std::size_t>(k)];
      else
        ++list_reads;
    }
    BlockSlotSums sums;
    for (std::size_t m = 0; m < end - begin; ++m) {
      const double start[8] = {1.0, -2.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0};
      std::memcpy(sums.sum(m), start, sizeof start);
    }
    sumSlotsOfBlock(v, begin, end, sums);
    for (std::size_t i = begin; i < end; ++i) {
      double f[3] = {1.0, -2.0, 0.25}, a[3] = {0.0, 0.0, 0.0};
      plain.accumulate(i, f, a);
      EXPECT_TRUE(sameBits(sums.sum(i - begin), f, 3)) << "particle " << i;
      EXPECT_TRUE(sameBits(sums.sum(i - begin) + 3, a, 3)) << "particle " << i;
    }
  }
  EXPECT_GT(list_reads, 0u) << "some chunks should read earlier threads' slots from the list";
}
