// The cell list and the two-level Verlet list (candidates within the skin, the
// force list within a fraction of it) against an O(N^2) search.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "measurements.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

using IdPair = std::pair<std::int64_t, std::int64_t>;

template <class List>
std::set<IdPair> listedPairs(const System& s, const List& list) {
  const ParticleStore& p = s.particles();
  std::set<IdPair> out;
  for (std::size_t i = 0; i + 1 < list.row_start.size(); ++i)
    for (std::int32_t k = list.row_start[i]; k < list.row_start[i + 1]; ++k) {
      const std::int64_t a = p.ids()[i], b = p.ids()[list.second[static_cast<std::size_t>(k)]];
      out.insert({std::min(a, b), std::max(a, b)});
    }
  return out;
}

std::set<IdPair> bruteForcePairs(const System& s, double skin) {
  const ParticleStore& p = s.particles();
  std::set<IdPair> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double reach = p.radius()[i] + p.radius()[j] + skin;
      if ((p.position(j) - p.position(i)).squaredNorm() < reach * reach) {
        const std::int64_t a = p.ids()[i], b = p.ids()[j];
        out.insert({std::min(a, b), std::max(a, b)});
      }
    }
  return out;
}

// Rows of the first member, each ascending in the second.
template <class List>
void expectRowsAreWellFormed(const List& list, std::size_t n) {
  ASSERT_EQ(list.row_start.size(), n + 1);
  for (std::size_t i = 0; i < n; ++i)
    for (std::int32_t k = list.row_start[i]; k < list.row_start[i + 1]; ++k) {
      if constexpr (requires { list.first; }) {
        EXPECT_EQ(list.first[static_cast<std::size_t>(k)], static_cast<std::int32_t>(i));
      }
      EXPECT_GT(list.second[static_cast<std::size_t>(k)], static_cast<std::int32_t>(i));
      if (k > list.row_start[i]) {
        EXPECT_GT(list.second[static_cast<std::size_t>(k)], list.second[static_cast<std::size_t>(k) - 1]);
      }
    }
}

void expectListIsWellFormed(const System& s) {
  const PairList& list = s.pairs();
  const std::size_t n = s.particles().size();
  expectRowsAreWellFormed(s.candidates(), n);
  expectRowsAreWellFormed(list, n);
  // The transpose names every slot exactly once, under its second member.
  std::vector<int> seen(list.size(), 0);
  for (std::size_t j = 0; j < n; ++j)
    for (std::int32_t s2 = list.partner_start[j]; s2 < list.partner_start[j + 1]; ++s2) {
      const std::int32_t k = list.partner_slot[static_cast<std::size_t>(s2)];
      EXPECT_EQ(list.second[static_cast<std::size_t>(k)], static_cast<std::int32_t>(j));
      ++seen[static_cast<std::size_t>(k)];
    }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }));
}

}  // namespace

class NeighbourSearch : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(NeighbourSearch, MatchesBruteForceBeforeAndAfterReordering) {
  const double skin = 5e-5, r_min = 1.25e-4;
  System s = makeSystem(sandLaw(), skin);
  // About 3000 polydisperse spheres (Rmax/Rmin = 2) at a packing-like density.
  addRandomCloud(s, 3000, r_min, Eigen::Vector3d::Zero(), Eigen::Vector3d(5e-3, 5e-3, 5e-3), GetParam());
  const double gap = s.params().force_gap_fraction * skin;
  const std::set<IdPair> expected = bruteForcePairs(s, skin);  // file order
  const std::set<IdPair> expected_close = bruteForcePairs(s, gap);
  ASSERT_LT(expected_close.size(), expected.size());
  s.updateNeighbours();  // sorts by cell, then lists
  EXPECT_EQ(listedPairs(s, s.candidates()), expected);
  EXPECT_EQ(listedPairs(s, s.pairs()), expected_close);
  expectListIsWellFormed(s);
  // The store really was reordered, and the ids travelled with the particles.
  bool reordered = false;
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    reordered |= s.particles().ids()[i] != static_cast<std::int64_t>(i);
  EXPECT_TRUE(reordered);
  EXPECT_EQ(bruteForcePairs(s, skin), expected);

  // Move everything a little, rebuild again (a second reordering): still exact.
  Random rng(GetParam() + 1);
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    for (int c = 0; c < 3; ++c) s.particles().pos(c)[i] += rng.uniform(-1e-4, 1e-4);
  s.invalidateNeighbours();
  s.updateNeighbours();
  EXPECT_EQ(listedPairs(s, s.candidates()), bruteForcePairs(s, skin));
  EXPECT_EQ(listedPairs(s, s.pairs()), bruteForcePairs(s, gap));
  expectListIsWellFormed(s);
}

INSTANTIATE_TEST_SUITE_P(Seeds, NeighbourSearch, ::testing::Values(1u, 2u, 3u));

TEST(NeighbourSearchHashed, FarFlungParticlesUseTheHashAndStayExact) {
  const double skin = 5e-5, r_min = 1.25e-4;
  System s = makeSystem(sandLaw(), skin);
  addRandomCloud(s, 2000, r_min, Eigen::Vector3d::Zero(), Eigen::Vector3d(4e-3, 4e-3, 4e-3), 7);
  // A few particles far away make the bounding box enormous.
  s.addParticle({Eigen::Vector3d(50.0, -30.0, 20.0), r_min, kDensity});
  s.addParticle({Eigen::Vector3d(50.0 + 2.2 * r_min, -30.0, 20.0), r_min, kDensity});
  s.addParticle({Eigen::Vector3d(-40.0, 10.0, -5.0), r_min, kDensity});
  s.updateNeighbours();
  CellGrid probe;
  probe.build(s.particles().pos(0), s.particles().pos(1), s.particles().pos(2), s.particles().size(), 4 * r_min + skin);
  EXPECT_TRUE(probe.hashed());
  EXPECT_EQ(listedPairs(s, s.candidates()), bruteForcePairs(s, skin));
  EXPECT_EQ(listedPairs(s, s.pairs()), bruteForcePairs(s, s.params().force_gap_fraction * skin));
  expectListIsWellFormed(s);
}

// One particle at the centre of each cell of a dims[0] x dims[1] x dims[2]
// grid of edge h; returns their cell coordinates in the grid's bucket order.
std::vector<std::array<int, 3>> cellsInBucketOrder(const std::array<int, 3>& dims) {
  const double h = 1e-3;
  std::vector<double> records;  // (x, y, z, r) a particle, as the store holds them
  std::vector<std::array<int, 3>> cell;
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) {
        records.insert(records.end(), {(i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h, 0.1 * h});
        cell.push_back({i, j, k});
      }
  CellGrid grid;
  const double* base = records.data();
  grid.build(Lane<const double>(base), Lane<const double>(base + 1), Lane<const double>(base + 2), cell.size(), h);
  EXPECT_FALSE(grid.hashed());
  std::vector<std::array<int, 3>> ordered;
  for (const std::int32_t old : grid.sortedOrder()) ordered.push_back(cell[static_cast<std::size_t>(old)]);
  return ordered;
}

// The dense grid's numbering: a Morton curve below and above a zone of
// kLayeredCells layers either side of the middle plane across the longest
// axis, and the zone layer by layer, so that a cut at the middle of the
// particles is a plane.
TEST(CellNumbering, TheMiddleLayersComeLayerByLayerBetweenTwoMortonHalves) {
  const int k = static_cast<int>(CellGrid::kLayeredCells);
  for (int axis = 0; axis < 3; ++axis) {
    std::array<int, 3> dims = {10, 10, 10};
    dims[static_cast<std::size_t>(axis)] = 24;  // the zone: layers 8-15 along `axis`
    const auto ordered = cellsInBucketOrder(dims);
    ASSERT_EQ(ordered.size(), 2400u);
    const auto along = [axis](const std::array<int, 3>& c) { return c[static_cast<std::size_t>(axis)]; };
    const int lower = 12 - k, upper = 12 + k;
    // The Morton half below (100 cells a layer), the zone, the half above.
    const std::size_t zone_begin = 100 * static_cast<std::size_t>(lower),
                      zone_end = 100 * static_cast<std::size_t>(upper);
    for (std::size_t r = 0; r < ordered.size(); ++r) {
      const int u = along(ordered[r]);
      if (r < zone_begin) {
        EXPECT_LT(u, lower) << "rank " << r << ", axis " << axis;
      } else if (r < zone_end) {
        EXPECT_EQ(u, lower + static_cast<int>((r - zone_begin) / 100)) << "rank " << r << ", axis " << axis;
      } else {
        EXPECT_GE(u, upper) << "rank " << r << ", axis " << axis;
      }
    }
    // Each Morton half opens with its first 2 x 2 x 2 block, each layer with its first 2 x 2 square.
    for (const std::size_t start : {std::size_t{0}, zone_end}) {
      std::set<std::array<int, 3>> block(ordered.begin() + static_cast<std::ptrdiff_t>(start),
                                         ordered.begin() + static_cast<std::ptrdiff_t>(start + 8));
      std::array<int, 3> corner = {0, 0, 0};
      corner[static_cast<std::size_t>(axis)] = start == 0 ? 0 : upper;
      for (int d = 0; d < 8; ++d)
        EXPECT_TRUE(block.count({corner[0] + (d & 1), corner[1] + (d >> 1 & 1), corner[2] + (d >> 2 & 1)}))
            << "axis " << axis << ", half from rank " << start;
    }
    for (int layer = 0; layer < 2 * k; ++layer) {
      const std::size_t start = zone_begin + 100 * static_cast<std::size_t>(layer);
      std::set<std::array<int, 3>> square(ordered.begin() + static_cast<std::ptrdiff_t>(start),
                                          ordered.begin() + static_cast<std::ptrdiff_t>(start + 4));
      for (int d = 0; d < 4; ++d) {
        std::array<int, 3> c = {0, 0, 0};
        c[static_cast<std::size_t>(axis)] = lower + layer;
        c[static_cast<std::size_t>((axis + 1) % 3)] = d & 1;
        c[static_cast<std::size_t>((axis + 2) % 3)] = d >> 1 & 1;
        EXPECT_TRUE(square.count(c)) << "axis " << axis << ", layer " << lower + layer;
      }
    }
  }
}

TEST(NeighbourSearch, RebuildsOnlyWhenHalfTheSkinIsUsed) {
  const double skin = 1e-5;
  System s = makeSystem(sandLaw(0.0), skin);
  s.addParticle({Eigen::Vector3d::Zero(), 1e-4, 1e12, Eigen::Vector3d(0.1, 0, 0)});
  s.setTimeStep(1e-6);  // 0.1 um per step: half the skin is 50 steps
  s.step();
  const std::uint64_t after_first = s.rebuildCount();
  s.run(48);
  EXPECT_EQ(s.rebuildCount(), after_first);
  s.run(5);
  EXPECT_EQ(s.rebuildCount(), after_first + 1);
}

// A sphere moving at constant speed: the force list (gap 0.2 x 10 um) is
// refreshed every 1 um of travel without a cell search, and the cell search
// comes when the travel adds up to half the skin.
TEST(NeighbourSearch, RefreshesTheForceListEveryHalfGapAndSearchesEveryHalfSkin) {
  SystemParams sp;
  sp.skin = 1e-5;
  sp.force_gap_fraction = 0.2;
  System s(linearSpringLaw(sandLaw(0.0)), sp);
  s.addParticle({Eigen::Vector3d::Zero(), 1e-4, 1e12, Eigen::Vector3d(0.1, 0, 0)});
  s.setTimeStep(1e-6);  // 0.1 um per step
  s.step();
  const std::uint64_t rebuilds = s.rebuildCount(), refreshes = s.refreshCount();
  s.run(9);
  EXPECT_EQ(s.refreshCount(), refreshes);
  s.run(3);
  EXPECT_EQ(s.refreshCount(), refreshes + 1);
  EXPECT_EQ(s.rebuildCount(), rebuilds);
  s.run(48 - 12);
  EXPECT_EQ(s.rebuildCount(), rebuilds);
  s.run(5);
  EXPECT_EQ(s.rebuildCount(), rebuilds + 1);
  EXPECT_GE(s.refreshCount(), refreshes + 4);
}

namespace {

// A packing's system, its particles kept in their order (no sort at the cell
// search), so that the gather order of every particle is the same whenever
// the lists are rebuilt: a 20 um skin, local damping 0.7.
System unsortedPackingSystem(double force_gap_fraction) {
  SystemParams sp;
  sp.skin = 2e-5;
  sp.local_damping = 0.7;
  sp.sort_by_cell = false;
  sp.force_gap_fraction = force_gap_fraction;
  return System(linearSpringLaw(sandLaw()), sp);
}

// The busy packing of the determinism test, with the particles kept in their
// order (no sort at the cell search), so that the gather order of every
// particle is the same whenever the lists are rebuilt.
std::vector<double> runPackingWithForceGap(double force_gap_fraction, std::uint64_t& refreshes) {
  System s = unsortedPackingSystem(force_gap_fraction);
  addBusyBox(s);
  s.run(2000);
  refreshes = s.refreshCount();
  return particleColumns(s);
}

}  // namespace

// Leaving out the pairs beyond the force gap changes nothing: they cannot
// touch before the next refresh, and their force and history are zero.
TEST(NeighbourSearch, TheForceListGivesTheBitsOfTheFullList) {
  std::uint64_t refreshes_full = 0;
  const std::vector<double> full = runPackingWithForceGap(1.0, refreshes_full);
  EXPECT_EQ(refreshes_full, 0u);
  for (double gap : {0.2, 0.05}) {  // 0.05: the default
    std::uint64_t refreshes_short = 0;
    const std::vector<double> close = runPackingWithForceGap(gap, refreshes_short);
    ASSERT_GT(refreshes_short, 2u) << "the run should refresh the force list";
    ASSERT_EQ(full.size(), close.size());
    EXPECT_EQ(std::memcmp(full.data(), close.data(), full.size() * sizeof(double)), 0) << "gap " << gap;
  }
}

namespace {

// A gas of 512 spheres at up to 2 m/s, their gaps 0.4 radii at the start, in
// a box of still walls, in the default order policy (sorted only at the
// scheduled checks), run for `steps` steps; the steps at which a cell search
// ran, each counted as the step it preceded.
std::vector<double> runSortedGasWithForceGap(double force_gap_fraction, int steps,
                                             std::vector<std::uint64_t>& searched_at, bool& resorted) {
  SystemParams sp;
  sp.skin = 2e-5;
  sp.force_gap_fraction = force_gap_fraction;
  System s(linearSpringLaw(sandLaw()), sp);
  const double r = 1e-4, squeeze = -0.2;
  addSqueezedLattice(s, 8, r, squeeze, 0.1, 2.0, 5);
  addBoxWalls(s, latticeSide(8, r, squeeze), 1e6, 0.475);
  s.setTimeStep(1e-8);
  searched_at.clear();
  std::vector<std::int64_t> first_order;
  const auto ids = [&s] {
    return std::vector<std::int64_t>(s.particles().ids(), s.particles().ids() + s.particles().size());
  };
  for (int k = 0; k < steps; ++k) {
    const std::uint64_t before = s.rebuildCount();
    s.step();
    if (s.rebuildCount() != before) searched_at.push_back(s.stepCount() - 1);
    if (k == 0) first_order = ids();
  }
  resorted = first_order != ids();
  return particleColumns(s);
}

}  // namespace

// When the lists are rebuilt never changes the bits, even where the cell
// searches sort the particles: a search the skin asks for keeps their order,
// which changes only at the scheduled sorts, decided by the positions alone.
// (Until 2026-12-24 every search sorted, so that a run whose force list was
// refreshed at other steps searched at other steps and summed in another order.)
TEST(NeighbourSearch, WhenTheListsAreSearchedNeverChangesTheBits) {
  std::vector<std::uint64_t> searched_full, searched_short;
  bool resorted = false;
  const std::vector<double> full = runSortedGasWithForceGap(1.0, 4000, searched_full, resorted);
  ASSERT_GT(searched_full.size(), 2u) << "the run should search more than at its start";
  ASSERT_TRUE(resorted) << "the gas should wear its order enough for a scheduled sort";
  bool searched_elsewhere = false;
  for (double gap : {0.5, 0.2, 0.1, 0.05}) {
    const std::vector<double> close = runSortedGasWithForceGap(gap, 4000, searched_short, resorted);
    searched_elsewhere = searched_elsewhere || searched_short != searched_full;
    ASSERT_EQ(full.size(), close.size());
    EXPECT_EQ(std::memcmp(full.data(), close.data(), full.size() * sizeof(double)), 0) << "gap " << gap;
  }
  EXPECT_TRUE(searched_elsewhere) << "the force gap should move the searches, or the test shows nothing";
}

// A cell search between steps (after an edit, a mass scale, a time step)
// carries the last forces of pair and wall contacts, so a particle's net force
// is still there, to rounding (the search reorders the sums).
TEST(NeighbourSearch, ARebuildBetweenStepsKeepsTheNetForces) {
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  addSqueezedLattice(s, 6, 1e-4, 0.002, 0.002, 0.5, 5);
  addBoxWalls(s, latticeSide(6, 1e-4, 0.002), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.0, 0.0, -1.0);
  s.setTimeStep(1e-8);
  s.run(2000);
  auto byId = [&] {
    std::map<std::int64_t, Eigen::Vector3d> out;
    for (std::size_t i = 0; i < s.particles().size(); ++i) out[s.particles().ids()[i]] = netForce(s, i);
    return out;
  };
  const auto before = byId();
  const Coordination was = coordination(s);
  ASSERT_GT(was.wall_contacts, 20u) << "the test needs spheres pressed against the walls";
  const std::uint64_t rebuilds = s.rebuildCount();
  s.invalidateNeighbours();
  s.updateNeighbours();
  ASSERT_EQ(s.rebuildCount(), rebuilds + 1);
  const auto after = byId();
  // Rounding is relative to the contact forces summed, not to their small net.
  double largest = 0.0;
  for (std::size_t k = 0; k < s.pairs().size(); ++k) largest = std::max(largest, s.pairs().forceOnFirst(k).norm());
  ASSERT_GT(largest, 0.0);
  for (const auto& [id, f] : before) EXPECT_LT((after.at(id) - f).norm(), 1e-13 * largest) << "particle " << id;
  EXPECT_EQ(coordination(s).wall_contacts, was.wall_contacts);
  EXPECT_EQ(coordination(s).contacts, was.contacts);
}

TEST(NeighbourSearch, AForceGapOutsideTheSkinIsRefused) {
  SystemParams sp;
  sp.skin = 1e-5;
  for (double bad : {0.0, -0.1, 1.5}) {
    sp.force_gap_fraction = bad;
    EXPECT_THROW(System(linearSpringLaw(sandLaw()), sp), std::invalid_argument) << bad;
  }
}

// A refresh between steps (setTimeStep and measurements call updateNeighbours)
// keeps the forces of the last step: measurements still see every contact.
TEST(NeighbourSearch, ARefreshBetweenStepsKeepsTheLastForces) {
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  const int per_side = 8;
  const double r = 1e-4, squeeze = 0.002;
  addSqueezedLattice(s, per_side, r, squeeze, 0.002, 0.5, 5);
  addBoxWalls(s, latticeSide(per_side, r, squeeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -1.0);  // the lid shears and descends
  s.setTimeStep(1e-8);
  auto forces = [&] {
    std::map<IdPair, Eigen::Vector3d> out;
    const PairList& list = s.pairs();
    for (std::size_t k = 0; k < list.size(); ++k)
      if (list.carriesForce(k)) out[{list.first[k], list.second[k]}] = list.forceOnFirst(k);
    return out;
  };
  // And of the wall contacts touching, by sphere id and wall.
  auto wall_forces = [&] {
    std::map<std::pair<std::int64_t, std::int32_t>, Eigen::Vector3d> out;
    const WallContactList& wc = s.wallContacts();
    for (std::size_t i = 0; i + 1 < wc.row_start.size(); ++i)
      for (std::int32_t e = wc.row_start[i]; e < wc.row_start[i + 1]; ++e) {
        const std::size_t k = static_cast<std::size_t>(e);
        if (wc.stiffness[k] != 0.0)
          out[{s.particles().ids()[i], wc.wall[k]}] = Eigen::Vector3d(wc.force[0][k], wc.force[1][k], wc.force[2][k]);
      }
    return out;
  };
  bool refreshed_between_steps = false;
  for (int k = 0; k < 20000 && !refreshed_between_steps; ++k) {
    s.step();
    const auto before = forces();
    const auto walls_before = wall_forces();
    const std::uint64_t refreshes = s.refreshCount(), rebuilds = s.rebuildCount();
    s.updateNeighbours();
    if (s.refreshCount() == refreshes || s.rebuildCount() != rebuilds) continue;
    refreshed_between_steps = true;
    ASSERT_GT(before.size(), 500u);
    ASSERT_GT(walls_before.size(), 100u);
    EXPECT_EQ(forces(), before);
    EXPECT_EQ(wall_forces(), walls_before);
  }
  EXPECT_TRUE(refreshed_between_steps);
}

// --- Wall contacts: candidates within the skin, the contact list within the gap.

namespace {

// A system for a sphere or two against walls: a 10 um skin.
constexpr double kFewSpheresSkin = 1e-5;
System fewSpheresSystem(double force_gap_fraction) {
  SystemParams sp;
  sp.skin = kFewSpheresSkin;
  sp.force_gap_fraction = force_gap_fraction;
  return System(linearSpringLaw(sandLaw()), sp);
}

// The force on wall 0 along z (N) after each of `steps` steps.
std::vector<double> firstWallForceZ(System& s, int steps) {
  std::vector<double> forces;
  for (int k = 0; k < steps; ++k) {
    s.step();
    forces.push_back(s.walls()[0].force.z());
  }
  return forces;
}

void expectSameBits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

using IdWall = std::pair<std::int64_t, std::int32_t>;

// (id, wall) of every sphere whose surface is within `reach` of a wall's.
std::set<IdWall> bruteForceWalls(const System& s, double reach) {
  const ParticleStore& p = s.particles();
  std::set<IdWall> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t w = 0; w < s.walls().size(); ++w) {
      const WallGap gap = wallGap(s.walls()[w], p.position(i), p.radius()[i], reach);
      if (gap.applies && gap.distance < p.radius()[i] + reach) out.insert({p.ids()[i], static_cast<std::int32_t>(w)});
    }
  return out;
}

std::set<IdWall> listedWalls(const System& s) {
  const WallContactList& wc = s.wallContacts();
  std::set<IdWall> out;
  for (std::size_t i = 0; i + 1 < wc.row_start.size(); ++i)
    for (const std::int32_t w : wc.row(i)) out.insert({s.particles().ids()[i], w});
  return out;
}

std::set<IdWall> wallCandidates(const System& s) {
  const WallCandidateList& c = s.wallCandidates();
  std::set<IdWall> out;
  for (std::size_t k = 0; k < c.size(); ++k)
    out.insert({s.particles().ids()[static_cast<std::size_t>(c.particle[k])], c.wall[k]});
  return out;
}

}  // namespace

// A cloud in an NGI-like device: three rings of one stack, the middle one
// offset, and disc caps. After each cell search the candidates are the walls
// within the skin and the contact list those within the force list's gap.
TEST(WallContactLists, MatchBruteForceAfterEachSearch) {
  const double skin = 5e-5, r_min = 1.25e-4, R = 2.5e-3, H = 3e-3;
  System s = makeSystem(sandLaw(), skin);
  addRandomCloud(s, 3000, r_min, Eigen::Vector3d(-R, -R, 0.0), Eigen::Vector3d(R, R, H), 11);
  for (int k = 0; k < 3; ++k)
    s.addWall(Wall::cylinder("ring", Eigen::Vector3d(k == 1 ? 1e-4 : 0.0, 0.0, 0.0), R, k * H / 3, (k + 1) * H / 3)
                  .inStack(0)
                  .withMaterial(1e6, 0.475));
  s.addWall(
      Wall::plane("cap-", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).boundedByDisc(R).withMaterial(1e6, 0.475));
  s.addWall(Wall::plane("cap+", Eigen::Vector3d(0.0, 0.0, H), -Eigen::Vector3d::UnitZ())
                .boundedByDisc(R)
                .withMaterial(1e6, 0.475));
  const double gap = s.params().force_gap_fraction * skin;
  Random rng(12);
  for (int search = 0; search < 3; ++search) {
    s.invalidateNeighbours();
    s.updateNeighbours();
    const std::set<IdWall> within_skin = bruteForceWalls(s, skin), within_gap = bruteForceWalls(s, gap);
    ASSERT_GT(within_gap.size(), 50u) << "the test needs spheres at the walls";
    ASSERT_LT(within_gap.size(), within_skin.size()) << "the test needs candidates beyond the gap";
    EXPECT_EQ(wallCandidates(s), within_skin);
    EXPECT_EQ(listedWalls(s), within_gap);
    const WallCandidateList& c = s.wallCandidates();
    for (std::size_t k = 1; k < c.size(); ++k)
      EXPECT_TRUE(c.particle[k - 1] < c.particle[k] ||
                  (c.particle[k - 1] == c.particle[k] && c.wall[k - 1] < c.wall[k]))
          << "candidate " << k << " out of order";
    for (std::size_t i = 0; i < s.particles().size(); ++i)
      for (int q = 0; q < 3; ++q) s.particles().pos(q)[i] += rng.uniform(-1e-4, 1e-4);
  }
}

// Spheres 4 um apart and 2 um from the walls (twice the force list's gap),
// flying at up to 0.5 m/s, the lid descending and shearing and one side
// closing in: at every step every sphere touching a wall is in the contact
// list, though the list is refreshed from the candidates many times between
// searches and new contacts begin all the time.
TEST(WallContactLists, HoldEveryTouchingSphereWhileParticlesAndWallsMove) {
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  const int per_side = 8;
  const double r = 1e-4, squeeze = -0.02;
  addSqueezedLattice(s, per_side, r, squeeze, 0.0, 0.5, 5);
  addBoxWalls(s, latticeSide(per_side, r, squeeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -1.0);
  s.walls()[1].velocity = Eigen::Vector3d(-0.5, 0.0, 0.0);
  s.setTimeStep(1e-8);
  ASSERT_TRUE(bruteForceWalls(s, 1.5e-6).empty()) << "the spheres should start clear of the walls";
  std::set<IdWall> touched;
  for (int k = 0; k < 3000; ++k) {
    s.step();
    s.updateNeighbours();  // as the next step would: the list it evaluates
    const std::set<IdWall> listed = listedWalls(s);
    for (const IdWall& touching : bruteForceWalls(s, 0.0)) {
      touched.insert(touching);
      ASSERT_TRUE(listed.count(touching)) << "step " << k << ": sphere " << touching.first << " touches wall "
                                          << touching.second << " but is not in the contact list";
    }
  }
  EXPECT_GT(touched.size(), 150u) << "the test needs many contacts to begin";
  EXPECT_GT(s.refreshCount(), 5 * s.rebuildCount()) << "the test should refresh the list far more often than search";
}

// A sphere at rest and a wall closing in: only the wall's travel says when to
// refresh the contact list, and only once it has come as far as the sphere
// was (not every half gap). Each step's force is the bits of a run that
// evaluates every candidate (a gap of the whole skin).
TEST(WallContactLists, AWallsTravelRefreshesTheList) {
  auto run = [](double force_gap_fraction, std::uint64_t& refreshes_before_contact, std::uint64_t& refreshes) {
    System s = fewSpheresSystem(force_gap_fraction);
    const double r = 1e-4;
    s.addParticle({Eigen::Vector3d::Zero(), r, kDensity});
    // 3 um away, well within half the skin: no cell search before contact.
    s.addWall(
        Wall::plane("lid", Eigen::Vector3d(0.0, 0.0, r + 3e-6), -Eigen::Vector3d::UnitZ()).withMaterial(1e6, 0.475));
    // A floor 2 um below, which the sphere meets once the lid has pushed it.
    s.addWall(
        Wall::plane("floor", Eigen::Vector3d(0.0, 0.0, -r - 2e-6), Eigen::Vector3d::UnitZ()).withMaterial(1e6, 0.475));
    s.walls()[0].velocity = Eigen::Vector3d(0.0, 0.0, -0.25);  // 5 nm a step
    s.setTimeStep(2e-8);
    std::vector<double> forces;
    for (int k = 0; k < 900; ++k) {
      s.step();
      forces.push_back(s.walls()[0].force.z());
      forces.push_back(s.walls()[1].force.z());
      if (k == 590) refreshes_before_contact = s.refreshCount();  // the lid 50 nm away
    }
    refreshes = s.refreshCount();
    EXPECT_EQ(s.rebuildCount(), 1u) << "the wall should not travel half the skin";
    return forces;
  };
  std::uint64_t before_full = 0, refreshes_full = 0, before = 0, refreshes = 0;
  const std::vector<double> full = run(1.0, before_full, refreshes_full), near = run(0.05, before, refreshes);
  double lid_most = 0.0, floor_most = 0.0;
  for (std::size_t k = 0; k < full.size(); k += 2) lid_most = std::max(lid_most, full[k]);
  for (std::size_t k = 1; k < full.size(); k += 2) floor_most = std::min(floor_most, full[k]);
  EXPECT_GT(lid_most, 0.0) << "the lid should meet the sphere";
  EXPECT_LT(floor_most, 0.0) << "the sphere should meet the floor";
  EXPECT_EQ(before, 0u) << "the lid's 3 um to the sphere are 12 half gaps, but no sphere was nearer";
  EXPECT_GT(refreshes, 0u);
  expectSameBits(full, near);
}

// A sphere and a wall closing in on each other, each by less than half the
// gap, but together by more than the sphere was from the wall: the two
// travels add up. The force is the bits of a run that evaluates every candidate.
TEST(WallContactLists, ASphereAndAWallClosingTogetherRefreshTheList) {
  auto run = [](double force_gap_fraction) {
    System s = fewSpheresSystem(force_gap_fraction);
    const double r = 1e-4, gap = 0.05 * kFewSpheresSkin;  // the default gap, 0.5 um
    // In 100 steps the sphere rises 0.45 of the gap and the lid comes down 0.6
    // of it, from just beyond the gap: they meet in the last few steps.
    s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d(0.0, 0.0, 0.1125)});
    s.addWall(Wall::plane("lid", Eigen::Vector3d(0.0, 0.0, r + 1.02 * gap), -Eigen::Vector3d::UnitZ())
                  .withMaterial(1e6, 0.475));
    s.walls()[0].velocity = Eigen::Vector3d(0.0, 0.0, -0.15);
    s.setTimeStep(2e-8);
    return firstWallForceZ(s, 100);
  };
  const std::vector<double> full = run(1.0), near = run(0.05);
  EXPECT_GT(full.back(), 0.0) << "the sphere and the lid should meet";
  expectSameBits(full, near);
}

namespace {

// Spheres flying in an NGI-like device whose walls all move: three rings of
// one stack, the middle one shearing, the cylinder closing in (radial
// velocity), the top cap (a disc) descending and sliding in its plane.
// Particles kept in their order; returns every particle column's bits.
std::vector<double> runMovingStack(double force_gap_fraction, std::uint64_t& refreshes, std::size_t& wall_touches) {
  System s = unsortedPackingSystem(force_gap_fraction);
  const int per_side = 6;
  const double r = 1e-4, squeeze = -0.02;
  addSqueezedLattice(s, per_side, r, squeeze, 0.0, 0.5, 21);
  const double side = latticeSide(per_side, r, squeeze), pitch = side / per_side;
  const Eigen::Vector3d axis(side / 2, side / 2, 0.0);
  // The corner columns 4 um from the cylinder: sqrt(2) 2.5 pitches out, plus r.
  const double R = std::sqrt(2.0) * 2.5 * pitch + r + 4e-6;
  for (int k = 0; k < 3; ++k) {
    s.addWall(Wall::cylinder("ring", axis, R, k * side / 3, (k + 1) * side / 3).inStack(0).withMaterial(1e6, 0.475));
    s.walls().back().radial_velocity = -0.2;
  }
  s.walls()[1].velocity = Eigen::Vector3d(0.3, 0.0, 0.0);
  s.addWall(Wall::plane("cap-", axis, Eigen::Vector3d::UnitZ()).boundedByDisc(R).withMaterial(1e6, 0.475));
  s.addWall(Wall::plane("cap+", axis + Eigen::Vector3d(0.0, 0.0, side), -Eigen::Vector3d::UnitZ())
                .boundedByDisc(R)
                .withMaterial(1e6, 0.475));
  s.walls().back().velocity = Eigen::Vector3d(0.2, 0.0, -0.5);
  s.setTimeStep(1e-8);
  wall_touches = 0;
  for (int k = 0; k < 3000; ++k) {
    s.step();
    for (const Wall& w : s.walls()) wall_touches += static_cast<std::size_t>(w.contact_count);
  }
  refreshes = s.refreshCount();
  return particleColumns(s);
}

}  // namespace

// Rings of a stack, a sliding disc and a closing cylinder: evaluating only
// the entries within the gap gives every sphere the bits of evaluating every
// candidate (a ring's verdict depends on the other rings of its row).
TEST(WallContactLists, MovingRingsAndCapsGiveTheBitsOfEveryCandidate) {
  std::uint64_t refreshes_full = 0, refreshes = 0;
  std::size_t touches_full = 0, touches = 0;
  const std::vector<double> full = runMovingStack(1.0, refreshes_full, touches_full);
  const std::vector<double> near = runMovingStack(0.05, refreshes, touches);
  EXPECT_GT(touches_full, 3000u * 8u) << "the test needs spheres on the walls";
  EXPECT_GT(refreshes, 10u);
  EXPECT_EQ(touches, touches_full);
  expectSameBits(full, near);
}

// A disc sliding in its plane under a sphere at rest just beyond its rim: no
// distance closes, only the extent, and the wall's travel still refreshes
// the list in time. The force is the bits of a run that evaluates every candidate.
TEST(WallContactLists, ADiscSlidingUnderASphereRefreshesTheList) {
  auto run = [](double force_gap_fraction) {
    System s = fewSpheresSystem(force_gap_fraction);
    const double r = 1e-4, gap = 0.05 * kFewSpheresSkin, disc = 1e-3;
    // Beyond the rim by three times the gap, and 0.1 um deep were the disc under it.
    s.addParticle({Eigen::Vector3d(disc + 3.0 * gap, 0.0, r - 1e-7), r, kDensity});
    s.addWall(Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())
                  .boundedByDisc(disc)
                  .withMaterial(1e6, 0.475));
    s.walls()[0].velocity = Eigen::Vector3d(0.25, 0.0, 0.0);  // 5 nm a step: under the sphere at step 300
    s.setTimeStep(2e-8);
    return firstWallForceZ(s, 400);
  };
  const std::vector<double> full = run(1.0), near = run(0.05);
  EXPECT_EQ(full[250], 0.0) << "the sphere should still be beyond the rim";
  EXPECT_LT(*std::min_element(full.begin(), full.end()), 0.0) << "the disc should have slid under the sphere";
  expectSameBits(full, near);
}
