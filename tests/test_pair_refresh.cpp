// The force list refreshed in its own arrays (refreshPairList) against a
// fresh build (buildPairList): every array the same, on any thread count,
// whether the list shrinks, grows into its room, or would outgrow it.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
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
  // Every other slot carries no force (a pair not touching), so that it may
  // leave the list; one that carries a force stays however far it moved.
  for (std::size_t k = 0; k < out.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      const bool carries = k % 2 == 0;
      out.result[k].force[c] = carries ? -static_cast<double>(k) - c - 1.0 : 0.0;
      out.result[k].arm[c] = carries ? static_cast<double>(k + c) : 0.0;
    }
  return out;
}

// The pairs of `list` that carry a force.
PairList carrying(const PairList& list) {
  PairList out;
  for (std::size_t k = 0; k < list.size(); ++k)
    if (list.carriesForce(k)) out.first.push_back(list.first[k]), out.second.push_back(list.second[k]);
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

// Whether two arrays hold the same bits (== would take -0 for +0).
template <class V>
bool sameBits(const V& a, const V& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(typename V::value_type)) == 0;
}

void expectSameList(const PairList& a, const PairList& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(sameBits(a.first, b.first));
  EXPECT_TRUE(sameBits(a.second, b.second));
  EXPECT_TRUE(sameBits(a.row_start, b.row_start));
  EXPECT_TRUE(sameBits(a.partner_start, b.partner_start));
  EXPECT_TRUE(sameBits(a.partner_slot, b.partner_slot));
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t h = 0; h < a.history.size(); ++h)
    EXPECT_TRUE(sameBits(a.history[h], b.history[h])) << "column " << h;
  EXPECT_TRUE(sameBits(a.result, b.result));
}

// A copy of `list` whose arrays hold room for `slots`.
PairList withRoom(const PairList& list, std::size_t slots) {
  PairList out = list;
  out.first.reserve(slots), out.second.reserve(slots), out.partner_slot.reserve(slots), out.result.reserve(slots);
  for (auto& column : out.history) column.reserve(slots);
  return out;
}

TEST(PairRefresh, InItsOwnArraysGivesTheFreshListOnAnyThreadCount) {
  RestoreThreads restore;
  const System s = steppedLattice();
  const PairList before = labelled(s.pairs());
  const double skin = s.params().skin, gap = s.params().force_gap_fraction * skin;
  const int history_size = static_cast<int>(before.history.size());
  ASSERT_GT(before.size(), 1000u);
  // A wider gap grows the list (the threads' blocks move up), a narrower one
  // shrinks it (they move down); the moves make pairs both leave and join in
  // the same rows.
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
    EXPECT_EQ(pairsNotIn(carrying(before), fresh), 0u) << "every pair that carries a force should stay";
    if (c.gap == gap && c.reach > 0.0) {
      EXPECT_GT(pairsNotIn(before, fresh), 0u) << "some pairs should leave";
      EXPECT_GT(pairsNotIn(fresh, before), 0u) << "some pairs should join";
    }
    for (int threads : {1, 2, 3, 4}) {
      omp_set_num_threads(threads);
      PairList in_place = withRoom(before, std::max(before.size(), fresh.size()));
      const std::uint64_t serial = in_place.serial;
      const void* first_data = in_place.first.data();
      const void* result_data = in_place.result.data();
      ASSERT_TRUE(refreshPairList(particles, s.candidates(), c.gap, history_size, in_place)) << threads << " threads";
      SCOPED_TRACE("gap " + std::to_string(c.gap * 1e6) + " um, moves up to " + std::to_string(c.reach * 1e6) +
                   " um, " + std::to_string(threads) + " threads");
      expectSameList(in_place, fresh);
      EXPECT_NE(in_place.serial, serial) << "a refreshed list is a new list for the step's caches";
      EXPECT_EQ(in_place.first.data(), first_data) << "the refresh should keep the list's arrays";
      EXPECT_EQ(in_place.result.data(), result_data) << "the refresh should keep the list's arrays";
    }
  }
}

// Fewer particles than threads (empty blocks), an old list with no pairs, and
// a call from inside a parallel region (a team of one, fewer than the threads).
TEST(PairRefresh, EmptyBlocksAnEmptyListAndATeamOfOneGiveTheFreshList) {
  RestoreThreads restore;
  System s = testing::makeSystem(testing::sandLaw(), 5e-5);
  testing::addSqueezedLattice(s, 2, 1e-3, 0.01, 0.0, 0.0, 3);  // 8 spheres, each touching three
  s.updateNeighbours();
  const PairList before = labelled(s.pairs());
  const int history_size = static_cast<int>(before.history.size());
  const double gap = s.params().force_gap_fraction * s.params().skin;
  ASSERT_GT(before.size(), 0u);
  PairList fresh;
  buildPairList(s.particles(), s.candidates(), gap, history_size, {}, before, fresh);
  omp_set_num_threads(16);
  PairList in_place = withRoom(before, fresh.size());
  ASSERT_TRUE(refreshPairList(s.particles(), s.candidates(), gap, history_size, in_place));
  expectSameList(in_place, fresh);

  PairList none = before;
  for (auto* v : {&none.first, &none.second, &none.partner_slot}) v->clear();
  none.result.clear();
  for (auto& column : none.history) column.clear();
  std::fill(none.row_start.begin(), none.row_start.end(), 0);
  PairList fresh_from_none;
  buildPairList(s.particles(), s.candidates(), gap, history_size, {}, none, fresh_from_none);
  PairList in_place_from_none = withRoom(none, fresh_from_none.size());
  ASSERT_TRUE(refreshPairList(s.particles(), s.candidates(), gap, history_size, in_place_from_none));
  expectSameList(in_place_from_none, fresh_from_none);

  omp_set_num_threads(4);
  PairList in_a_team = withRoom(before, fresh.size());
  bool refreshed = false;
#pragma omp parallel num_threads(2)
#pragma omp single
  refreshed = refreshPairList(s.particles(), s.candidates(), gap, history_size, in_a_team);
  ASSERT_TRUE(refreshed);
  expectSameList(in_a_team, fresh);
}

TEST(PairRefresh, AListThatWouldOutgrowItsArraysIsLeftAsItWas) {
  const System s = steppedLattice();
  const PairList before = labelled(s.pairs());
  const int history_size = static_cast<int>(before.history.size());
  const double gap = s.params().force_gap_fraction * s.params().skin;
  PairList copy = before;
  copy.first.shrink_to_fit(), copy.second.shrink_to_fit(), copy.result.shrink_to_fit();
  ASSERT_FALSE(refreshPairList(s.particles(), s.candidates(), 3.0 * gap, history_size, copy));
  expectSameList(copy, before);
  EXPECT_EQ(copy.serial, before.serial);
  // Nor is one whose history has other columns than the law's.
  PairList other_law = withRoom(before, 2 * before.size());
  ASSERT_FALSE(refreshPairList(s.particles(), s.candidates(), gap, history_size + 1, other_law));
  expectSameList(other_law, before);
}

// A list the cell search did not give (its candidates changed since) is
// not refreshed in place, whichever thread's rows the stray pair lies in.
TEST(PairRefresh, APairThatIsNoCandidateIsLeftToAFreshBuild) {
  RestoreThreads restore;
  omp_set_num_threads(2);
  const System s = steppedLattice();
  const PairList labelled_list = labelled(s.pairs());
  const int history_size = static_cast<int>(labelled_list.history.size());
  const double gap = s.params().force_gap_fraction * s.params().skin;
  for (const std::size_t slot : {std::size_t{0}, labelled_list.size() - 1}) {
    PairList list = withRoom(labelled_list, labelled_list.size() + 100);
    CandidateList fewer = s.candidates();
    const std::size_t row = static_cast<std::size_t>(list.first[slot]);
    const std::int32_t dropped = list.second[slot];
    auto& second = fewer.second;
    const auto at =
        std::find(second.begin() + fewer.row_start[row], second.begin() + fewer.row_start[row + 1], dropped);
    ASSERT_NE(at, second.begin() + fewer.row_start[row + 1]);
    second.erase(at);
    for (std::size_t i = row + 1; i < fewer.row_start.size(); ++i) --fewer.row_start[i];
    EXPECT_FALSE(refreshPairList(s.particles(), fewer, gap, history_size, list)) << "slot " << slot;
    expectSameList(list, labelled_list);
  }
}

// A system's refreshes work in the list's own arrays (a built list has room
// to grow), and its run keeps the bits of one whose list holds every
// candidate (NeighbourSearch.TheForceListGivesTheBitsOfTheFullList).
TEST(PairRefresh, ASystemRefreshesItsListInItsOwnArrays) {
  System s = steppedLattice();
  const std::uint64_t rebuilds = s.rebuildCount();
  int refreshes = 0, in_place = 0;
  for (int k = 0; k < 4000 && s.rebuildCount() == rebuilds; ++k) {
    const void* data = s.pairs().result.data();
    const std::uint64_t before = s.refreshCount();
    s.step();
    if (s.refreshCount() == before || s.rebuildCount() != rebuilds) continue;
    ++refreshes;
    in_place += s.pairs().result.data() == data ? 1 : 0;
  }
  EXPECT_GE(refreshes, 2) << "the run should refresh the list before its next cell search";
  EXPECT_EQ(in_place, refreshes) << "every refresh should keep the list's arrays";
}

}  // namespace
}  // namespace dem
