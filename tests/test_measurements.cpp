// Stress, porosity, coordination and equilibrium measures on states with known answers.
#include <gtest/gtest.h>

#include <cmath>

#include "measurements.h"
#include "random.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {
// Two equal spheres stacked between a floor and a lid, in exact static
// equilibrium: every contact carries the same force F.
struct Stack {
  System system = makeSystem(sandLaw());
  double r = 1e-4, force = 0.0, height = 0.0;
};

Stack makeStack() {
  Stack st;
  const double r = st.r, kw = 1e6, F = 0.01;
  const double k_wall = 4 * kModulus * r * kw / (4 * kModulus * r + kw);
  const double k_pair = 2 * kModulus * r;
  const double dw = F / k_wall, dp = F / k_pair;
  st.force = F;
  st.height = 4 * r - 2 * dw - dp;
  st.system.addParticle({Eigen::Vector3d(0, 0, r - dw), r, kDensity});
  st.system.addParticle({Eigen::Vector3d(0, 0, 3 * r - dw - dp), r, kDensity});
  st.system.addWall(Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(kw, 0.5));
  st.system.addWall(
      Wall::plane("lid", Eigen::Vector3d(0, 0, st.height), -Eigen::Vector3d::UnitZ()).withMaterial(kw, 0.5));
  st.system.computeForces();
  return st;
}
}  // namespace

TEST(Measurements, LoveWeberStressOfAStackIsForceTimesHeightOverVolume) {
  Stack st = makeStack();
  const double a = 1e-3;
  const Region region = Region::box(Eigen::Vector3d(-a, -a, 0), Eigen::Vector3d(a, a, st.height));
  const Eigen::Matrix3d sigma = averageStress(st.system, region);
  const double expected = st.force * st.height / region.volume();
  EXPECT_NEAR(sigma(2, 2), expected, 1e-9 * expected);
  EXPECT_NEAR(sigma(0, 0), 0.0, 1e-12 * expected);
  EXPECT_NEAR(sigma(0, 2), 0.0, 1e-12 * expected);
  // The lid carries F over its (notional) area 4 a^2, times H/V * V/H: the same number.
  EXPECT_NEAR(st.system.walls()[1].force.z() / (4 * a * a), expected, 1e-9 * expected);
}

TEST(Measurements, CoordinationCountsWallsAndExcludesRattlers) {
  Stack st = makeStack();
  st.system.addParticle({Eigen::Vector3d(5e-4, 0, 2e-4), st.r, kDensity});  // a floating rattler
  st.system.computeForces();
  const Coordination z = coordination(st.system);
  EXPECT_EQ(z.contacts, 1u);
  EXPECT_EQ(z.wall_contacts, 2u);
  EXPECT_EQ(z.rattlers, 1u);
  EXPECT_NEAR(z.mean, 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(z.mechanical, 2.0, 1e-15);  // (2*1 + 2 - 0) / (3 - 1 - 0)
}

TEST(Measurements, EquilibriumHasNoUnbalancedForce) {
  Stack st = makeStack();
  EXPECT_LT(unbalancedForceRatio(st.system), 1e-9);
  st.system.walls()[1].origin.z() -= 1e-8;  // squeeze the lid: now out of balance
  st.system.computeForces();
  EXPECT_GT(unbalancedForceRatio(st.system), 0.1);
}

TEST(Measurements, PorosityCountsTheInsideOfCutSpheres) {
  System s = makeSystem(sandLaw());
  const double r = 1e-4;
  s.addParticle({Eigen::Vector3d(5e-4, 5e-4, 5e-4), r, kDensity});  // wholly inside
  s.addParticle({Eigen::Vector3d(5e-4, 5e-4, 0.0), r, kDensity});   // half inside
  s.addParticle({Eigen::Vector3d(0.0, 0.0, 5e-4), r, kDensity});    // a quarter inside (edge)
  s.addParticle({Eigen::Vector3d(5e-4, 5e-4, 3e-3), r, kDensity});  // outside
  const Region box = Region::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-3, 1e-3, 1e-3));
  const double v = 4.0 / 3.0 * kPi * r * r * r;
  const double solid = (1.0 - porosity(s, box)) * box.volume();
  EXPECT_NEAR(solid, 1.75 * v, 0.01 * v);
  const Region cyl = Region::cylinder(5e-4, 5e-4, 4e-4, 0.0, 1e-3);
  EXPECT_NEAR((1.0 - porosity(s, cyl)) * cyl.volume(), 1.5 * v, 0.01 * v);
}

// porosity skips the quadrature lattice for a sphere whose centre lies
// farther from the boundary than any lattice point (spheres pressed against
// the walls): it must give the lattice's value there, bit for bit, on both
// sides of the boundary, near faces, edges, corners and the cylinder's
// curved wall and rim.
TEST(Measurements, InsideFractionIsTheLatticesEvenWhereItSkipsIt) {
  const double r = 1e-4;  // m
  const Region box = Region::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-3, 1e-3, 1e-3));
  const Region cyl = Region::cylinder(5e-4, 5e-4, 4e-4, 0.0, 1e-3);
  Random rng(7);
  int cut = 0, near_but_whole = 0;
  for (int k = 0; k < 3000; ++k) {
    const bool in_box = k % 2 == 0;
    const Region& region = in_box ? box : cyl;
    // A centre between 0.9 r and 1.02 r from a face (or the curved wall),
    // on either side, now and then near an edge or a corner too.
    const double depth = rng.uniform(0.9, 1.02) * r;
    const double inside = rng.uniform() < 0.5 ? 1.0 : -1.0;
    const double d = inside * depth;
    const double y = rng.uniform() < 0.3 ? rng.uniform(-1.0, 1.0) * r : 5e-4;
    const double z = rng.uniform() < 0.3 ? rng.uniform(-1.0, 1.0) * r : 5e-4;
    Eigen::Vector3d c;
    if (in_box) {
      c = Eigen::Vector3d(d, y, z);  // by the x = 0 face
    } else {
      const double angle = rng.uniform(0.0, 6.283185307179586);
      const double rho = 4e-4 - d;
      c = Eigen::Vector3d(5e-4 + rho * std::cos(angle), 5e-4 + rho * std::sin(angle), z);
    }
    const double lattice = detail::latticeInsideFraction(region, c, r);
    EXPECT_EQ(detail::insideFraction(region, c, r), lattice) << "centre " << c.transpose() << " r " << r;
    cut += lattice > 0.0 && lattice < 1.0;
    near_but_whole += (lattice == 0.0 || lattice == 1.0) && std::abs(region.signedDistance(c)) < r;
  }
  EXPECT_GT(cut, 300) << "some spheres should be cut by the lattice's count";
  EXPECT_GT(near_but_whole, 150) << "some spheres within r of the boundary should still count whole";
  // Where the bound is tight: outside a corner of the box, along the lattice
  // point farthest from the centre, (21, 11, 3) r / 24. Just nearer, that one
  // point lies inside the box; just farther, none does.
  const Eigen::Vector3d farthest = Eigen::Vector3d(21.0, 11.0, 3.0) * (r / 24.0);
  const double nearer = detail::latticeInsideFraction(box, -(1.0 - 1e-6) * farthest, r);
  EXPECT_GT(nearer, 0.0);
  EXPECT_EQ(detail::insideFraction(box, -(1.0 - 1e-6) * farthest, r), nearer);
  EXPECT_EQ(detail::latticeInsideFraction(box, -(1.0 + 1e-6) * farthest, r), 0.0);
  EXPECT_EQ(detail::insideFraction(box, -(1.0 + 1e-6) * farthest, r), 0.0);
}

// A raise of the mass scale keeps each particle's momentum and angular
// momentum: its velocity and spin fall by the ratio, and no kinetic energy
// is added. With the velocities kept, the 7e5-fold raise at the start of a
// case's consolidation made the spins left from generation 7e5 times as
// energetic, and the packing blew apart where they rubbed.
TEST(Measurements, RaisingTheMassScaleKeepsMomentumAndAddsNoEnergy) {
  System s = makeSystem(sandLaw());
  const double r = 1e-4;
  s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d(0.3, 0, 0.4)});
  s.particles().setAngularVelocity(0, Eigen::Vector3d(0, 10, 0));
  const double m = sphereMass(r, kDensity);
  const double before = kineticEnergy(s);
  s.setMassScale(4.0);
  const Eigen::Vector3d v = s.particles().velocity(0), w = s.particles().angularVelocity(0);
  EXPECT_NEAR((4.0 * m * v - m * Eigen::Vector3d(0.3, 0, 0.4)).norm(), 0.0, 1e-12 * m);
  EXPECT_NEAR((w - Eigen::Vector3d(0, 2.5, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(kineticEnergy(s), before / 4.0, 1e-12 * before);
  // Back down: the velocities rise again, and the energy with them.
  s.setMassScale(1.0);
  EXPECT_NEAR((s.particles().velocity(0) - Eigen::Vector3d(0.3, 0, 0.4)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(kineticEnergy(s), before, 1e-12 * before);
}

TEST(Measurements, KineticEnergyUsesScaledMassesAndSpin) {
  System s = makeSystem(sandLaw());
  s.setMassScale(4.0);
  const double r = 1e-4;
  s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d(0.3, 0, 0.4)});
  s.particles().setAngularVelocity(0, Eigen::Vector3d(0, 10, 0));
  const double m = 4.0 * sphereMass(r, kDensity);
  const double expected = 0.5 * m * 0.25 + 0.5 * 0.4 * m * r * r * 100.0;
  EXPECT_NEAR(kineticEnergy(s), expected, 1e-12 * expected);
}
