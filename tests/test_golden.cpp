// Golden values: a 32-sphere seeded packing in a box, run for 1000 steps. The
// numbers below were produced by this engine (commit that introduced this file)
// and pin the whole step: neighbour search, law, walls, damping, integration.
// A change that moves them must say why in its commit message.
#include <gtest/gtest.h>

#include <cstdio>

#include "measurements.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {
struct Golden {
  double pair_force_sum;  // N, sum of |f| over pair contacts
  double stress_zz;       // Pa, Love-Weber over the box
  double lid_force_z;     // N
  double force_id5_x;     // N
  double position_id1_z;  // m
  double spin_id9_y;      // rad/s
  std::size_t contacts;
};

Golden measure() {
  System s = makeSystem(sandLaw(), 2e-5, 0.3);
  addSqueezedLattice(s, 4, 1e-4, 0.003, 0.01, 0.2, 2019);
  // Keep the lower two layers: 32 spheres (ids run over the lattice as (a 4 + b) 4 + c).
  std::vector<std::int64_t> upper;
  for (std::int64_t id = 0; id < 64; ++id)
    if (id % 4 >= 2) upper.push_back(id);
  s.removeParticles(upper);
  const double side = latticeSide(4, 1e-4, 0.003);
  addBoxWalls(s, side, 1e6, 0.3);
  s.walls()[5].origin.z() = latticeSide(2, 1e-4, 0.003);
  s.walls()[5].velocity = Eigen::Vector3d(0.05, 0, -0.5);
  s.setTimeStep(1e-8);
  s.run(1000);
  Golden g{};
  const PairList& pairs = s.pairs();
  for (std::size_t k = 0; k < pairs.size(); ++k) g.pair_force_sum += pairs.forceOnFirst(k).norm();
  g.stress_zz = averageStress(
      s, Region::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(side, side, s.walls()[5].origin.z())))(2, 2);
  g.lid_force_z = s.walls()[5].force.z();
  const ParticleStore& p = s.particles();
  g.force_id5_x = netForce(s, indexOfId(p, 5)).x();
  g.position_id1_z = p.pos(2)[indexOfId(p, 1)];
  g.spin_id9_y = p.angVel(1)[indexOfId(p, 9)];
  g.contacts = coordination(s).contacts;
  return g;
}
}  // namespace

TEST(Golden, SeededPackingMatchesRecordedValues) {
  const Golden g = measure();
  std::printf("golden: %.15e %.15e %.15e %.15e %.15e %.15e %zu\n", g.pair_force_sum, g.stress_zz, g.lid_force_z,
              g.force_id5_x, g.position_id1_z, g.spin_id9_y, g.contacts);
  // Recorded values; 1e-8 relative allows for FMA contraction and vector width on
  // other builds (native and portable builds differ by about 1e-9 here).
  const Golden expected{2.247638544794506e+01,
                        2.089464800284433e+07,
                        1.424394589218860e+01,
                        7.672237617167670e-05,
                        2.960035757849717e-04,
                        9.772244620865867e+01,
                        54};
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-8 * std::max(std::abs(b), 1e-30); };
  EXPECT_TRUE(near(g.pair_force_sum, expected.pair_force_sum)) << g.pair_force_sum;
  EXPECT_TRUE(near(g.stress_zz, expected.stress_zz)) << g.stress_zz;
  EXPECT_TRUE(near(g.lid_force_z, expected.lid_force_z)) << g.lid_force_z;
  // One particle's net force is a small residual of large contact forces: judge it on their scale.
  const double mean_contact_force = expected.pair_force_sum / static_cast<double>(expected.contacts);
  EXPECT_NEAR(g.force_id5_x, expected.force_id5_x, 1e-8 * mean_contact_force);
  EXPECT_TRUE(near(g.position_id1_z, expected.position_id1_z)) << g.position_id1_z;
  EXPECT_TRUE(near(g.spin_id9_y, expected.spin_id9_y)) << g.spin_id9_y;
  EXPECT_EQ(g.contacts, expected.contacts);
  EXPECT_GT(g.contacts, 10u);
}
