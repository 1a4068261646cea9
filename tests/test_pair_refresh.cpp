// The force list refreshed in its own arrays (refreshPairList) against a
// fresh build (buildPairList): every array the same, on any thread count,
// whether the list shrinks, grows into its room, or would outgrow it.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <set>
#include <string>
#include <utility>

#include "pair_list.h"
#include "test_support.h"

namespace dem {
namespace {

struct RestoreThreads {
  int count = omp_get_max_threads();
  ~RestoreThreads() { omp_set_num_threads(count); }
};

// A busy packing after some steps, so that its force list carries histories
// and forces; then every history and result set to distinct values, so that
// a slot carried to the wrong place shows.
System steppedLattice() {
  System s = testing::makeSystem(testing::sandLaw(), 5e-5);
  testing::addSqueezedLattice(s, 12, 1e-3, 0.01, 0.1, 0.05, 7);
  s.updateNeighbours();
  s.setTimeStep(0.2 * s.criticalTimeStep());
  for (int k = 0; k < 50; ++k) s.step();
  return s;
}

PairList labelled(const PairList& list) {
  PairList out = list;
  for (std::size_t h = 0; h < out.history.size(); ++h)
    for (std::size_t k = 0; k < out.size(); ++k) out.history[h][k] = 1.0 + static_cast<double>(k) + 0.25 * h;
  for (std::size_t k = 0; k < out.size(); ++k)
    for (int c = 0; c < 3; ++c) out.result[k].force[c] = -static_cast<double>(k) - c, out.result[k].arm[c] = k + c;
  return out;
}

// The particles moved at random by up to `reach` (m) along each axis.
ParticleStore moved(const ParticleStore& particles, double reach, std::uint64_t seed) {
  ParticleStore out = particles;
  Random rng(seed);
  for (int c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < out.size(); ++i) out.pos(c)[i] += rng.uniform(-reach, reach);
  return out;
}

// Pairs of `a` that `b` does not hold.
std::size_t pairsNotIn(const PairList& a, const PairList& b) {
  std::set<std::pair<std::int32_t, std::int32_t>> held;
  for (std::size_t k = 0; k < b.size(); ++k) held.emplace(b.first[k], b.second[k]);
  std::size_t count = 0;
  for (std::size_t k = 0; k < a.size(); ++k) count += held.count({a.first[k], a.second[k]}) == 0 ? 1 : 0;
  return count;
}

void expectSameList(const PairList& a, const PairList& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a.first == b.first);
  EXPECT_TRUE(a.second == b.second);
  EXPECT_TRUE(a.row_start == b.row_start);
  EXPECT_TRUE(a.partner_start == b.partner_start);
  EXPECT_TRUE(a.partner_slot == b.partner_slot);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t h = 0; h < a.history.size(); ++h) EXPECT_TRUE(a.history[h] == b.history[h]) << "column " << h;
  for (std::size_t k = 0; k < a.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(a.result[k].force[c], b.result[k].force[c]) << "slot " << k;
      ASSERT_EQ(a.result[k].arm[c], b.result[k].arm[c]) << "slot " << k;
    }
}

TEST(PairRefresh, InItsOwnArraysGivesTheFreshListOnAnyThreadCount) {
  RestoreThreads restore;
  const System s = steppedLattice();
  const PairList before = labelled(s.pairs());
  const double skin = s.params().skin, gap = s.params().force_gap_fraction * skin;
  const int history_size = static_cast<int>(before.history.size());
  ASSERT_GT(before.size(), 1000u);
  // A wider gap grows the list, a narrower one shrinks it; the moves make
  // pairs both leave and join in the same rows.
  struct Case {
    double gap, reach;
  };
  for (const Case c : {Case{gap, 0.0}, Case{gap, 0.2 * gap}, Case{0.3 * gap, 0.2 * gap}, Case{3.0 * gap, 0.2 * gap}}) {
    const ParticleStore particles = moved(s.particles(), c.reach, 11);
    PairList fresh;
    buildPairList(particles, s.candidates(), c.gap, history_size, {}, before, fresh);
    if (c.gap > gap) {
      EXPECT_GT(fresh.size(), before.size());
    }
    if (c.gap < gap) {
      EXPECT_LT(fresh.size(), before.size());
    }
    if (c.gap == gap && c.reach > 0.0) {
      EXPECT_GT(pairsNotIn(before, fresh), 0u) << "some pairs should leave";
      EXPECT_GT(pairsNotIn(fresh, before), 0u) << "some pairs should join";
    }
    for (int threads : {1, 2, 3, 4}) {
      omp_set_num_threads(threads);
      PairList in_place = before;
      const std::size_t room = std::max(before.size(), fresh.size());
      in_place.first.reserve(room), in_place.second.reserve(room), in_place.partner_slot.reserve(room);
      in_place.result.reserve(room);
      for (auto& column : in_place.history) column.reserve(room);
      const std::uint64_t serial = in_place.serial;
      ASSERT_TRUE(refreshPairList(particles, s.candidates(), c.gap, in_place)) << threads << " threads";
      SCOPED_TRACE("gap " + std::to_string(c.gap * 1e6) + " um, moves up to " + std::to_string(c.reach * 1e6) +
                   " um, " + std::to_string(threads) + " threads");
      expectSameList(in_place, fresh);
      EXPECT_NE(in_place.serial, serial) << "a refreshed list is a new list for the step's caches";
    }
  }
}

TEST(PairRefresh, AListThatWouldOutgrowItsArraysIsLeftAsItWas) {
  const System s = steppedLattice();
  const PairList before = labelled(s.pairs());
  const double gap = s.params().force_gap_fraction * s.params().skin;
  PairList copy = before;
  copy.first.shrink_to_fit(), copy.second.shrink_to_fit(), copy.result.shrink_to_fit();
  ASSERT_FALSE(refreshPairList(s.particles(), s.candidates(), 3.0 * gap, copy));
  expectSameList(copy, before);
  EXPECT_EQ(copy.serial, before.serial);
}

// A list the cell search did not give (its candidates changed since) is
// not refreshed in place.
TEST(PairRefresh, APairThatIsNoCandidateIsLeftToAFreshBuild) {
  const System s = steppedLattice();
  PairList list = labelled(s.pairs());
  const double gap = s.params().force_gap_fraction * s.params().skin;
  CandidateList fewer = s.candidates();
  const std::size_t row = static_cast<std::size_t>(list.first[0]);
  const std::int32_t dropped = list.second[0];
  auto& second = fewer.second;
  const auto at = std::find(second.begin() + fewer.row_start[row], second.begin() + fewer.row_start[row + 1], dropped);
  ASSERT_NE(at, second.begin() + fewer.row_start[row + 1]);
  second.erase(at);
  for (std::size_t i = row + 1; i < fewer.row_start.size(); ++i) --fewer.row_start[i];
  const PairList before = list;
  EXPECT_FALSE(refreshPairList(s.particles(), fewer, gap, list));
  expectSameList(list, before);
}

}  // namespace
}  // namespace dem
