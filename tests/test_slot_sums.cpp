// The particle pass's flat segmented sum of a block's slots (slot_sums.h)
// against SlotView::accumulate, particle by particle, bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>

#include "pair_list.h"
#include "slot_sums.h"

using namespace dem;

namespace {

// A force list of random pairs over n particles, rows of 0 to 7 slots, and
// slot values over six orders of magnitude with both signs, so that any
// change in the order of a sum changes its bits.
PairList randomPairList(std::size_t n, std::mt19937_64& rng) {
  PairList list;
  std::uniform_int_distribution<int> row_length(0, 7);
  std::uniform_int_distribution<std::size_t> reach(1, 300);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    list.row_start.push_back(static_cast<std::int32_t>(list.first.size()));
    std::vector<std::int32_t> row;
    const int length = row_length(rng);
    for (int q = 0; q < length; ++q) row.push_back(static_cast<std::int32_t>(std::min(n - 1, i + reach(rng))));
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    for (std::int32_t j : row) {
      list.first.push_back(static_cast<std::int32_t>(i));
      list.second.push_back(j);
    }
  }
  list.row_start.push_back(static_cast<std::int32_t>(list.first.size()));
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
  std::uniform_real_distribution<double> exponent(-3.0, 3.0), sign(-1.0, 1.0);
  list.result.resize(list.size());
  for (PairResult& r : list.result) {
    for (double& x : r.force) x = std::copysign(std::pow(10.0, exponent(rng)), sign(rng));
    for (double& x : r.arm) x = std::copysign(std::pow(10.0, exponent(rng)), sign(rng));
  }
  return list;
}

}  // namespace

TEST(SlotSums, EachParticleOfABlockGetsTheBitsOfItsOwnAccumulation) {
  std::mt19937_64 rng(7);
  const std::size_t n = 1000;  // 7 whole blocks and a partial one
  const PairList list = randomPairList(n, rng);
  const SlotView view = list.slots();
  std::size_t checked_rows = 0;
  for (std::size_t begin = 0; begin < n; begin += kSlotSumBlock) {
    const std::size_t end = std::min(n, begin + kSlotSumBlock);
    BlockSlotSums sums;
    for (std::size_t i = begin; i < end; ++i) {
      double* s = sums.sum(i - begin);
      const double start[8] = {0.5 * static_cast<double>(i), -3.0, 1e-7, 0.0, 0.0, 0.0, 0.0, 0.0};
      std::memcpy(s, start, sizeof start);
    }
    sumSlotsOfBlock(view, begin, end, sums);
    for (std::size_t i = begin; i < end; ++i) {
      double f[3] = {0.5 * static_cast<double>(i), -3.0, 1e-7}, a[3] = {0.0, 0.0, 0.0};
      view.accumulate(i, f, a);
      const double* s = sums.sum(i - begin);
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(std::memcmp(&s[c], &f[c], sizeof(double)), 0) << "particle " << i << " force " << c;
        EXPECT_EQ(std::memcmp(&s[3 + c], &a[c], sizeof(double)), 0) << "particle " << i << " arm " << c;
      }
      checked_rows += list.row_start[i + 1] > list.row_start[i] && list.partner_start[i + 1] > list.partner_start[i];
    }
  }
  EXPECT_GT(checked_rows, n / 2);  // most particles have slots of both kinds
}
