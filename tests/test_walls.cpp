// Sphere-wall contacts: planes, bounded planes, cylinders and rings.
#include <gtest/gtest.h>

#include <algorithm>
#include <span>

#include "measurements.h"
#include "servo.h"
#include "test_support.h"
#include "wall_forces.h"

using namespace dem;
using namespace dem::testing;

namespace {
constexpr double kWallStiffness = 1.0e6;  // N/m
constexpr double kR = 1.0e-4;

double seriesStiffness(double r, double kw) {
  const double kb = 4 * kModulus * r;
  return kb * kw / (kb + kw);
}

Eigen::Vector3d particleForce(const System& s, std::size_t i) { return netForce(s, i); }
}  // namespace

TEST(Walls, PlanePushesAlongItsNormalWithSeriesStiffness) {
  System s = makeSystem(sandLaw());
  const double overlap = 2e-7;
  s.addParticle({Eigen::Vector3d(0.3e-3, -0.2e-3, kR - overlap), kR, kDensity});
  const std::size_t w = s.addWall(
      Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(kWallStiffness, 0.5));
  s.computeForces();
  const double expected = seriesStiffness(kR, kWallStiffness) * overlap;
  EXPECT_NEAR(particleForce(s, 0).z(), expected, 1e-12 * expected);
  EXPECT_NEAR(s.walls()[w].force.z(), -expected, 1e-12 * expected);
  EXPECT_NEAR(s.walls()[w].normal_force, expected, 1e-12 * expected);
  EXPECT_EQ(s.walls()[w].contact_count, 1);
  // Moment about the wall origin of the force at the contact point (x, y, 0).
  const Eigen::Vector3d arm(0.3e-3, -0.2e-3, 0.0);
  const Eigen::Vector3d moment = arm.cross(Eigen::Vector3d(0, 0, -expected));
  EXPECT_NEAR((s.walls()[w].moment - moment).norm(), 0.0, 1e-12 * moment.norm());
}

TEST(Walls, BoundedPlanesOnlyTouchWithinTheirOutline) {
  System s = makeSystem(sandLaw());
  const double overlap = 1e-7;
  s.addParticle({Eigen::Vector3d(0.5e-3, 0, kR - overlap), kR, kDensity});         // inside the disc
  s.addParticle({Eigen::Vector3d(2.0e-3, 0, kR - overlap), kR, kDensity});         // beyond its rim
  s.addParticle({Eigen::Vector3d(0.5e-3, 0, 1e-3 - kR + overlap), kR, kDensity});  // under the rectangle
  s.addParticle({Eigen::Vector3d(0, 1.5e-3, 1e-3 - kR + overlap), kR, kDensity});  // outside it
  s.addWall(Wall::plane("disc", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())
                .withMaterial(kWallStiffness, 0.0)
                .boundedByDisc(1e-3));
  s.addWall(Wall::plane("rect", Eigen::Vector3d(0, 0, 1e-3), -Eigen::Vector3d::UnitZ())
                .withMaterial(kWallStiffness, 0.0)
                .boundedByRectangle(Eigen::Vector3d::UnitX(), 1e-3, Eigen::Vector3d::UnitY(), 1e-3));
  s.computeForces();
  const auto& p = s.particles();
  const double f = seriesStiffness(kR, kWallStiffness) * overlap;
  EXPECT_NEAR(particleForce(s, indexOfId(p, 0)).z(), f, 1e-9 * f);
  EXPECT_EQ(particleForce(s, indexOfId(p, 1)).norm(), 0.0);
  EXPECT_NEAR(particleForce(s, indexOfId(p, 2)).z(), -f, 1e-9 * f);
  EXPECT_EQ(particleForce(s, indexOfId(p, 3)).norm(), 0.0);
}

TEST(Walls, CylinderPushesInwardsRadially) {
  System s = makeSystem(sandLaw());
  const double R = 2e-3, overlap = 3e-7, angle = 0.7;
  const double rho = R - kR + overlap;
  s.addParticle({Eigen::Vector3d(rho * std::cos(angle), rho * std::sin(angle), 0.5e-3), kR, kDensity});
  const std::size_t w =
      s.addWall(Wall::cylinder("side", Eigen::Vector3d::Zero(), R, 0.0, 1e-3).withMaterial(kWallStiffness, 0.3));
  s.computeForces();
  const double f = seriesStiffness(kR, kWallStiffness) * overlap;
  const Eigen::Vector3d expected = -f * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0);
  EXPECT_NEAR((particleForce(s, 0) - expected).norm(), 0.0, 1e-9 * f);
  EXPECT_NEAR((s.walls()[w].force + expected).norm(), 0.0, 1e-9 * f);
}

TEST(Walls, ShrinkingCylinderSqueezesASphere) {
  System s = makeSystem(sandLaw());
  const double R = 1e-3, gap = 1e-8;
  s.addParticle({Eigen::Vector3d(R - kR - gap, 0, 0.5e-3), kR, kDensity, Eigen::Vector3d::Zero(), flag::kFixed});
  const std::size_t w =
      s.addWall(Wall::cylinder("side", Eigen::Vector3d::Zero(), R, 0.0, 1e-3).withMaterial(kWallStiffness, 0.0));
  s.walls()[w].radial_velocity = -1e-2;
  s.setTimeStep(1e-7);
  s.run(100);  // the radius shrinks by 1e-7 m
  s.computeForces();
  const double overlap = 1e-7 - gap;
  const double f = seriesStiffness(kR, kWallStiffness) * overlap;
  EXPECT_NEAR(s.walls()[w].radius, R - 1e-7, 1e-15);
  EXPECT_NEAR(s.walls()[w].normal_force, f, 1e-6 * f);
  EXPECT_NEAR(particleForce(s, 0).x(), -f, 1e-6 * f);
  EXPECT_NEAR(s.walls()[w].force.x(), f, 1e-6 * f);
}

TEST(Walls, StackedRingsShareNoSphere) {
  // Two aligned rings of one stack meeting at z = 1 mm: a sphere near the
  // junction, on either side of it or on it, is pushed once, not twice.
  const double R = 2e-3, overlap = 2e-7;
  const double f = seriesStiffness(kR, kWallStiffness) * overlap;
  for (double z : {1e-3 - 0.5 * kR, 1e-3, 1e-3 + 0.5 * kR}) {
    System s = makeSystem(sandLaw());
    s.addParticle({Eigen::Vector3d(R - kR + overlap, 0, z), kR, kDensity});
    const std::size_t lower = s.addWall(
        Wall::cylinder("ring0", Eigen::Vector3d::Zero(), R, 0.0, 1e-3).withMaterial(kWallStiffness, 0.0).inStack(0));
    const std::size_t upper = s.addWall(
        Wall::cylinder("ring1", Eigen::Vector3d::Zero(), R, 1e-3, 2e-3).withMaterial(kWallStiffness, 0.0).inStack(0));
    s.computeForces();
    EXPECT_EQ(s.walls()[lower].contact_count + s.walls()[upper].contact_count, 1) << "z = " << z;
    EXPECT_EQ(s.walls()[z < 1e-3 ? lower : upper].contact_count, z == 1e-3 ? 0 : 1) << "z = " << z;
    EXPECT_NEAR((particleForce(s, 0) - Eigen::Vector3d(-f, 0, 0)).norm(), 0.0, 1e-9 * f) << "z = " << z;
  }
}

TEST(Walls, ARingTouchesASphereAboveItWithItsRim) {
  // A band on its own: a sphere whose centre is above the band meets its inner
  // top edge, along the line from its centre to the edge.
  const double R = 2e-3, top = 1e-3, gap = 0.6 * kR, rise = 0.5 * kR;
  System s = makeSystem(sandLaw());
  s.addParticle({Eigen::Vector3d(R - gap, 0, top + rise), kR, kDensity});
  const std::size_t w =
      s.addWall(Wall::cylinder("ring", Eigen::Vector3d::Zero(), R, 0.0, top).withMaterial(kWallStiffness, 0.0));
  s.computeForces();
  const Eigen::Vector3d to_edge(gap, 0.0, -rise);
  const double f = seriesStiffness(kR, kWallStiffness) * (kR - to_edge.norm());
  EXPECT_EQ(s.walls()[w].contact_count, 1);
  EXPECT_NEAR((particleForce(s, 0) + f * to_edge.normalized()).norm(), 0.0, 1e-9 * f);
}

TEST(Walls, ASphereCrossingBetweenOffsetRingsFeelsAContinuousForce) {
  // Sheared NGI rings are offset: here the upper ring sits 0.2 radii towards -x,
  // so at +x it protrudes and at -x the lower ring does. A sphere pressed into
  // the upper ring and moved down across the junction goes under the lip at +x
  // and meets the lower ring at -x; neither may happen all at once. (When a
  // sphere belonged to the ring its centre was in, the force jumped by
  // k * offset at the junction.)
  const double R = 2e-3, junction = 1e-3, offset = 0.2 * kR, overlap = 0.05 * kR;
  const double k = seriesStiffness(kR, kWallStiffness);
  for (double side : {1.0, -1.0}) {
    const double upper_face = R - side * offset;  // distance of the upper ring's face from the z axis
    const double x = side * (upper_face - kR + overlap);
    std::vector<double> force;
    const int positions = 1000;
    for (int q = 0; q <= positions; ++q) {
      const double z = junction + kR * (1.0 - 1.5 * static_cast<double>(q) / positions);  // from r above to r/2 below
      System s = makeSystem(sandLaw());
      s.addParticle({Eigen::Vector3d(x, 0, z), kR, kDensity});
      s.addWall(Wall::cylinder("ring0", Eigen::Vector3d::Zero(), R, 0.0, junction)
                    .withMaterial(kWallStiffness, 0.0)
                    .inStack(0));
      s.addWall(Wall::cylinder("ring1", Eigen::Vector3d(-offset, 0, 0), R, junction, 2e-3)
                    .withMaterial(kWallStiffness, 0.0)
                    .inStack(0));
      s.computeForces();
      force.push_back(particleForce(s, 0).norm());
    }
    double largest_jump = 0.0;
    for (std::size_t q = 1; q < force.size(); ++q)
      largest_jump = std::max(largest_jump, std::abs(force[q] - force[q - 1]));
    const double end_overlap = side > 0 ? 0.0 : overlap + offset;  // under the lip, or pressed into the lower ring
    EXPECT_NEAR(force.front(), k * overlap, 1e-9 * k * overlap) << "side " << side;
    EXPECT_NEAR(force.back(), k * end_overlap, 1e-9 * k * overlap) << "side " << side;
    // The distance to the rings changes no faster than the centre moves, so no
    // step changes the force by more than k * step (the old rule: k * offset).
    const double step = 1.5 * kR / positions;
    EXPECT_LE(largest_jump, k * step * (1.0 + 1e-9)) << "side " << side;
  }
}

TEST(Walls, ASphereKeepsItsTangentialSpringFromRingToRing) {
  // Frictional aligned rings moving up past a fixed sphere pressed into them:
  // the junction passes the sphere's centre before the contact slips, and the
  // tangential force goes on rising at ks u across it (a stack is one surface).
  const double mu = 0.3, overlap = 1e-7, u = 1e-3, dt = 5e-8, R = 2e-3, junction = 1e-3;
  const double kn = seriesStiffness(kR, kWallStiffness), fn = kn * overlap;
  const int slip = static_cast<int>(mu * fn / (kn * u * dt));
  const double crossing_rise = 0.5 * slip * u * dt;  // the junction reaches the centre half way to slip
  System s = makeSystem(sandLaw());
  s.addParticle({Eigen::Vector3d(R - kR + overlap, 0, junction + crossing_rise), kR, kDensity, Eigen::Vector3d::Zero(),
                 flag::kFixed});
  const std::size_t lower = s.addWall(
      Wall::cylinder("ring0", Eigen::Vector3d::Zero(), R, 0.0, junction).withMaterial(kWallStiffness, mu).inStack(0));
  const std::size_t upper = s.addWall(
      Wall::cylinder("ring1", Eigen::Vector3d::Zero(), R, junction, 2e-3).withMaterial(kWallStiffness, mu).inStack(0));
  for (std::size_t w : {lower, upper}) s.walls()[w].velocity = Eigen::Vector3d(0, 0, u);
  s.setTimeStep(dt);
  for (int step = 1; step < slip - 2; ++step) {
    s.step();
    EXPECT_NEAR(particleForce(s, 0).z(), kn * u * step * dt, 1e-9 * fn) << "step " << step;
    if (std::abs(step - slip / 2) > 1) {  // which ring touches, away from the crossing itself
      EXPECT_EQ(s.walls()[step < slip / 2 ? upper : lower].contact_count, 1) << "step " << step;
    }
  }
}

TEST(Walls, TranslatingRingPushesASphereAhead) {
  System s = makeSystem(sandLaw());
  const double R = 1e-3;
  s.addParticle({Eigen::Vector3d(R - kR - 1e-6, 0, 0.1e-3), kR, kDensity});
  const std::size_t ring =
      s.addWall(Wall::cylinder("ring", Eigen::Vector3d::Zero(), R, 0.0, 0.27e-3).withMaterial(kWallStiffness, 0.0));
  s.walls()[ring].velocity = Eigen::Vector3d(-0.1, 0, 0);  // the far side approaches the sphere
  s.useAutomaticTimeStep(0.2);
  double largest_push = 0.0;
  for (int step = 0; step < 4000; ++step) {
    s.step();
    largest_push = std::max(largest_push, s.walls()[ring].force.x());  // the sphere pushes back along +x
  }
  EXPECT_GT(largest_push, 0.0);
  EXPECT_LT(s.particles().velocity(0).x(), -0.1);  // kicked ahead of the ring
  EXPECT_NEAR(s.walls()[ring].origin.x(), -0.1 * s.time(), 1e-15);
}

TEST(Walls, SlidingOnAWallStartsAtMuFn) {
  // A fixed sphere pressed into a wall that moves sideways: the tangential force
  // rises at ks u, then holds at mu Fn.
  const double mu = 0.3, overlap = 1e-7, u = 1e-3, dt = 5e-8;
  System s = makeSystem(sandLaw());
  s.addParticle({Eigen::Vector3d(0, 0, kR - overlap), kR, kDensity, Eigen::Vector3d::Zero(), flag::kFixed});
  const std::size_t w = s.addWall(
      Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(kWallStiffness, mu));
  s.walls()[w].velocity = Eigen::Vector3d(u, 0, 0);
  s.setTimeStep(dt);
  const double kn = seriesStiffness(kR, kWallStiffness);
  const double fn = kn * overlap;
  const int slip = static_cast<int>(mu * fn / (kn * u * dt));
  for (int step = 1; step <= 2 * slip; ++step) {
    s.step();
    const Eigen::Vector3d fw = s.walls()[w].force;  // force on the wall
    if (step < slip - 2) {
      EXPECT_NEAR(-fw.x(), kn * u * step * dt, 1e-9 * fn);
    }
    if (step > slip + 2) {
      EXPECT_NEAR(-fw.x(), mu * fn, 1e-9 * fn);
    }
    EXPECT_NEAR(fw.z(), -fn, 1e-9 * fn);  // the floor is pushed down
  }
}

TEST(Servo, GainCorrectsTheChosenFractionOfTheError) {
  StressServo servo;
  servo.target_stress = 100e3;
  servo.relaxation = 0.5;
  const double area = 1e-4, k_sum = 1e7, dt = 1e-6;
  const double v = servo.inwardSpeed(80e3, area, k_sum, dt, 1e6);
  // One step moves the wall by v dt, which changes the force by k_sum v dt.
  EXPECT_NEAR(k_sum * v * dt / area, 0.5 * 20e3, 1e-9);
  servo.max_speed = 1e-3;
  EXPECT_DOUBLE_EQ(servo.inwardSpeed(-1e9, area, k_sum, dt, 1e6), 1e-3);
}

TEST(Servo, HoldsALidAtItsTargetStressOnAPacking) {
  // A damped packing in a box whose lid is servo-controlled: at equilibrium the
  // lid stress, and the packing's own Love-Weber stress, equal the target.
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  const int per_side = 6;
  const double r = 1e-4, squeeze = 0.001;
  addSqueezedLattice(s, per_side, r, squeeze, 0.003, 0.0, 3);
  const double side = latticeSide(per_side, r, squeeze);
  addBoxWalls(s, side, 1e6, 0.0);
  s.setMassScale(100.0);  // quasi-static: a slower, heavier packing settles in fewer steps
  s.useAutomaticTimeStep(0.2);
  StressServo servo;
  servo.target_stress = 50e3;  // Pa
  servo.relaxation = 0.2;
  servo.max_speed = 0.05;
  const double area = side * side;
  Wall& lid = s.walls()[5];
  for (int step = 0; step < 20000; ++step) {
    s.step();
    const double stress = lid.force.z() / area;  // particles push the lid up (+z)
    lid.velocity.z() = -servo.inwardSpeed(stress, area, lid.contact_stiffness_sum, s.timeStep(), 1e6);
  }
  const double lid_stress = lid.force.z() / area;
  EXPECT_NEAR(lid_stress, 50e3, 0.01 * 50e3);
  EXPECT_LT(std::abs(lid.velocity.z()), 1e-4);
  const Region box = Region::box(Eigen::Vector3d::Zero(), Eigen::Vector3d(side, side, lid.origin.z()));
  EXPECT_NEAR(averageStress(s, box)(2, 2), lid_stress, 0.03 * lid_stress);
  EXPECT_LT(unbalancedForceRatio(s), 0.01);
}

TEST(Walls, CylinderNormalForceAddsUpAllRoundWhileTheNetForceCancels) {
  System s = makeSystem(sandLaw());
  const double R = 1e-3, overlap = 2e-7;
  const double rho = R - kR + overlap;
  for (int k = 0; k < 4; ++k) {
    const double a = k * 0.5 * 3.14159265358979323846;
    s.addParticle({Eigen::Vector3d(rho * std::cos(a), rho * std::sin(a), 0.5e-3), kR, kDensity});
  }
  const std::size_t w =
      s.addWall(Wall::cylinder("side", Eigen::Vector3d::Zero(), R, 0.0, 1e-3).withMaterial(kWallStiffness, 0.0));
  s.computeForces();
  const double f = seriesStiffness(kR, kWallStiffness) * overlap;
  EXPECT_NEAR(s.walls()[w].normal_force, 4 * f, 1e-9 * f);
  EXPECT_NEAR(s.walls()[w].force.norm(), 0.0, 1e-9 * f);
}

// The step takes a sphere's wall gaps all at once (contactGaps); they must be
// contactGap's, entry by entry, for rings offset by shear, aligned rings (equal
// distances at a junction: ties), two stacks, a cap and a wall of no stack.
TEST(Walls, TheGapsOfAWholeRowAreThoseOfEachEntry) {
  const double R = 2e-3, ring_height = 0.4 * kR;
  std::vector<Wall> walls;
  walls.push_back(Wall::plane("cap", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()));
  for (int q = 0; q < 10; ++q) {
    const double shift = q < 5 ? 0.0 : 0.03 * kR * (q - 4);  // the lower five aligned, the upper ones sheared
    walls.push_back(Wall::cylinder("ring", Eigen::Vector3d(shift, 0, 0), R, q * ring_height, (q + 1) * ring_height)
                        .inStack(q < 8 ? 0 : 1));
  }
  std::vector<std::int32_t> row(walls.size());
  for (std::size_t w = 0; w < row.size(); ++w) row[w] = static_cast<std::int32_t>(w);
  std::vector<WallGap> gaps(row.size());
  int compared = 0, yielded = 0;
  std::vector<double> heights;
  for (int q = 0; q <= 80; ++q) heights.push_back((0.5 + 0.05 * q) * kR);
  // At a junction of two aligned rings both distances are equal: a tie.
  for (int q = 1; q < 5; ++q) heights.push_back(q * ring_height);
  for (const double z : heights) {
    for (double side : {1.0, -1.0}) {
      const Eigen::Vector3d centre(side * (R - 0.9 * kR), 0.1 * kR, z);
      contactGaps(walls, row, centre, kR, gaps);
      for (std::size_t a = 0; a < row.size(); ++a) {
        const WallGap one = contactGap(walls, row, a, centre, kR);
        ASSERT_EQ(gaps[a].applies, one.applies) << "wall " << a << " z " << z;
        ASSERT_EQ(gaps[a].distance, one.distance);
        ASSERT_EQ(gaps[a].normal, one.normal);
        ASSERT_EQ(gaps[a].surface_velocity, one.surface_velocity);
        ++compared;
        yielded += walls[a].stack >= 0 && !one.applies && wallGap(walls[a], centre, kR, 0.0).applies;
      }
    }
  }
  EXPECT_GT(compared, 500);
  EXPECT_GT(yielded, 100);  // the rule was exercised, not only the plain gaps
}

TEST(Walls, EveryEntryOfAChunkGetsTheForceOfItsOwnContact) {
  // The particle pass runs the law over all the wall entries of a chunk at
  // once (wall_forces.h), a loop that vectorises: each entry must still get
  // the force of its own contact, touching or not, in the vector body and in
  // the remainder alike.
  System s = makeSystem(sandLaw());
  const double r = 1e-4, squeeze = 0.01;
  addSqueezedLattice(s, 7, r, squeeze, 0.05, 1e-3, 5);
  addBoxWalls(s, latticeSide(7, r, squeeze), kWallStiffness, 0.3);
  s.walls()[5].velocity = Eigen::Vector3d(0.02, -0.01, -0.05);
  Random rng(6);
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    s.particles().setAngularVelocity(i, {rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-10, 10)});
  s.updateNeighbours();
  const auto& law = std::get<LinearSpringCoulomb<false>>(s.law());
  const ParticleStore& p = s.particles();
  const std::span<const Wall> walls(s.walls());
  WallContactList wc = s.wallContacts();  // every history starts at zero
  const double dt = 2e-8;
  const std::size_t n = p.size(), chunk = 128;
  int touching = 0, apart = 0;
  for (std::size_t begin = 0; begin < n; begin += chunk) {
    const std::size_t end = std::min(n, begin + chunk);
    const std::size_t first = static_cast<std::size_t>(wc.row_start[begin]);
    detail::WallEntryBatch batch;
    batch.reset(first, static_cast<std::size_t>(wc.row_start[end]) - first);
    for (std::size_t i = begin; i < end; ++i)
      detail::wallEntryInputs<3>(walls, wc, i, i - begin, p.positionRecords() + 4 * i, p.velocityRecords() + 4 * i,
                                 p.spinRecords() + 4 * i, batch);
    detail::wallEntryForces(law, dt, wc, batch);
    for (std::size_t i = begin; i < end; ++i) {
      const std::span<const std::int32_t> row = wc.row(i);
      for (std::size_t a = 0; a < row.size(); ++a) {
        const std::size_t e = static_cast<std::size_t>(wc.row_start[i]) + a;
        const Wall& wall = walls[static_cast<std::size_t>(row[a])];
        const double ri = p.radius()[i];
        const WallGap gap = contactGap(walls, row, static_cast<std::size_t>(row[a]), p.position(i), ri);
        const bool touches = gap.applies && gap.distance < ri;
        Eigen::Vector3d expected = Eigen::Vector3d::Zero();
        if (touches) {
          ContactPoint c;
          c.normal = gap.normal;
          c.overlap = ri - gap.distance;
          c.rel_velocity = gap.surface_velocity - p.velocity(i) - ri * p.angularVelocity(i).cross(gap.normal);
          c.radius_i = ri;
          c.radius_j = 0.0;
          c.effective_mass = 1.0 / p.invMass()[i];
          ShearHistory h = ShearHistory::Zero();
          expected = law.wallForce(c, wall.stiffness, wall.friction, dt, h);
          ++touching;
        } else {
          ++apart;
        }
        const double scale = 1e-12 * expected.norm() + 1e-30;
        for (int q = 0; q < 3; ++q) EXPECT_NEAR(-wc.force[q][e], expected[q], scale) << "entry " << e;
        EXPECT_NEAR(wc.normal_force[e], -expected.dot(gap.normal), scale) << "entry " << e;
        if (!touches) {
          EXPECT_EQ(wc.stiffness[e], 0.0) << "entry " << e;
          EXPECT_EQ(wc.history[0][e], 0.0) << "entry " << e;
        }
      }
    }
  }
  EXPECT_GT(touching, 100);
  EXPECT_GT(apart, 10);
}

TEST(Walls, EachWallsTotalsAreTheSumsOfItsEntriesOverEveryBlock) {
  // The particle pass sums each block's wall contacts and the step adds the
  // blocks up (wall_forces.h, System::reduceWallForces): over several blocks
  // and steps, every wall's totals must be those of its own entries, each once.
  System s = makeSystem(sandLaw());
  const double r = 1e-4, squeeze = 0.01;
  addSqueezedLattice(s, 12, r, squeeze, 0.05, 1e-3, 8);  // 1728 spheres: four blocks
  ASSERT_GT(blockCount(s.particles().size()), 3u);
  addBoxWalls(s, latticeSide(12, r, squeeze), kWallStiffness, 0.3);
  s.walls()[5].velocity = Eigen::Vector3d(0.02, -0.01, -0.05);
  s.setTimeStep(2e-8);
  s.run(3);
  const WallContactList& wc = s.wallContacts();
  int walls_touched = 0;
  for (std::size_t w = 0; w < s.walls().size(); ++w) {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero();
    double stiffness = 0.0, normal_force = 0.0;
    int contacts = 0;
    for (std::size_t e = 0; e < wc.size(); ++e) {
      if (static_cast<std::size_t>(wc.wall[e]) != w || wc.stiffness[e] == 0.0) continue;
      for (int c = 0; c < 3; ++c) force[c] += wc.force[c][e], moment[c] += wc.moment[c][e];
      stiffness += wc.stiffness[e], normal_force += wc.normal_force[e];
      ++contacts;
    }
    const Wall& wall = s.walls()[w];
    EXPECT_EQ(wall.contact_count, contacts) << wall.name;
    EXPECT_NEAR(wall.normal_force, normal_force, 1e-12 * std::abs(normal_force)) << wall.name;
    EXPECT_NEAR(wall.contact_stiffness_sum, stiffness, 1e-12 * stiffness) << wall.name;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(wall.force[c], force[c], 1e-12 * force.norm() + 1e-30) << wall.name << " force " << c;
      EXPECT_NEAR(wall.moment[c], moment[c], 1e-12 * moment.norm() + 1e-30) << wall.name << " moment " << c;
    }
    walls_touched += contacts > 40;
  }
  EXPECT_EQ(walls_touched, 6);  // every face pressed by dozens of spheres
}
