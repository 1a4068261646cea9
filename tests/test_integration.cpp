// The law of motion: local damping, locked rotation, momentum, time steps,
// and histories that survive rebuilds.
#include <gtest/gtest.h>

#include "measurements.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

TEST(LocalDamping, AmplitudeDecaysAsPFCTheoryPredicts) {
  // A sphere resting on a floor under gravity oscillates about its equilibrium.
  // With local damping alpha the spring is (1 - alpha) k while the sphere speeds
  // up and (1 + alpha) k while it slows down, so each half cycle scales the
  // amplitude by sqrt((1 - alpha) / (1 + alpha)).
  const double alpha = 0.2, r = 1e-4, kw = 1e5, g = 9.81;
  System s = makeSystem(sandLaw(), 5e-5, alpha);
  s.setGravity(Eigen::Vector3d(0, 0, -g));
  s.addWall(Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(kw, 0.0));
  const double m = sphereMass(r, kDensity);
  const double k = 4 * kModulus * r * kw / (4 * kModulus * r + kw);
  const double rest = m * g / k;  // equilibrium overlap
  const double amplitude = 0.5 * rest;
  s.addParticle({Eigen::Vector3d(0, 0, r - rest - amplitude), r, kDensity});
  const double period = 2 * kPi * std::sqrt(m / k);
  s.setTimeStep(period / 4000);
  std::vector<double> extremes;
  double previous_v = 0.0;
  for (int step = 0; step < 4000 * 3; ++step) {
    s.step();
    const double v = s.particles().vel(2)[0];
    if (step > 0 && (v > 0) != (previous_v > 0)) extremes.push_back(std::abs(s.particles().pos(2)[0] - (r - rest)));
    previous_v = v;
  }
  ASSERT_GE(extremes.size(), 4u);
  const double ratio = std::sqrt((1 - alpha) / (1 + alpha));
  double a = amplitude;
  for (double e : extremes) {
    a *= ratio;
    EXPECT_NEAR(e, a, 0.01 * amplitude);
  }
}

TEST(Integration, LockedParticlesKeepZeroAngularVelocity) {
  System s = makeSystem(sandLaw(), 5e-5, 0.0);
  addSqueezedLattice(s, 5, 1e-4, 0.002, 0.002, 0.5, 11);
  for (std::size_t i = 0; i < s.particles().size(); i += 2) s.particles().flags()[i] |= flag::kRotationLocked;
  s.useAutomaticTimeStep(0.2);
  s.run(3000);
  double free_spin = 0.0;
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    const double w = s.particles().angularVelocity(i).norm();
    if (s.particles().flags()[i] & flag::kRotationLocked)
      EXPECT_EQ(w, 0.0);
    else
      free_spin = std::max(free_spin, w);
  }
  EXPECT_GT(free_spin, 0.0);  // the unlocked ones did spin: the test had frictional contacts
}

TEST(Integration, MomentumIsConservedWithoutWalls) {
  System s = makeSystem(sandLaw(), 5e-5, 0.0);
  addSqueezedLattice(s, 8, 1e-4, 0.002, 0.002, 1.0, 5);
  s.useAutomaticTimeStep(0.2);
  auto momentum = [&] {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double scale = 0.0;
    for (std::size_t i = 0; i < s.particles().size(); ++i) {
      const double m = 1.0 / s.particles().invMass()[i];
      p += m * s.particles().velocity(i);
      scale += m * s.particles().velocity(i).norm();
    }
    return std::pair{p, scale};
  };
  const auto [p0, scale] = momentum();
  std::size_t max_contacts = 0;
  for (int chunk = 0; chunk < 20; ++chunk) {
    s.run(250);
    max_contacts = std::max(max_contacts, coordination(s).contacts);
  }
  EXPECT_GT(max_contacts, 0u);
  EXPECT_LT((momentum().first - p0).norm(), 1e-12 * scale);
}

TEST(TimeStep, AFixedStepAboveTheCriticalOneIsRefusedNamingBoth) {
  // A sphere pressed by six equal neighbours: its rotational bound
  // sqrt(I / (6 ks R^2)) = sqrt(0.4 m / (6 ks)) is the smallest in the system.
  System s = makeSystem(sandLaw());
  const double r = 1.25e-4, gap = 2 * r - 1e-6;
  s.addParticle({Eigen::Vector3d::Zero(), r, kDensity});
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0}) {
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      x[axis] = side * gap;
      s.addParticle({x, r, kDensity});
    }
  s.updateNeighbours();
  const double critical = s.criticalTimeStep();
  const double m = sphereMass(r, kDensity), ks = 2 * kModulus * r;
  EXPECT_NEAR(critical, std::sqrt(0.4 * m / (6 * ks)), 1e-12 * critical);
  try {
    s.setTimeStep(2e-5);  // the study's step, without its mass scaling
    FAIL() << "a step above the critical one was accepted";
  } catch (const TimeStepError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("2e-05 s"), std::string::npos) << msg;
    EXPECT_NE(msg.find("critical step"), std::string::npos) << msg;
  }
  // With enough density scaling the same step is accepted; lowering the
  // scaling again is refused, since the step no longer fits.
  s.setMassScale(std::pow(2e-5 / critical, 2) * 1.01);
  EXPECT_NO_THROW(s.setTimeStep(2e-5));
  EXPECT_THROW(s.setMassScale(1.0), TimeStepError);
}

TEST(History, SurvivesFrequentRebuildsAndReordering) {
  // The same sheared packing run twice, once with a neighbour rebuild (and so a
  // reordering) forced at every step: forces per particle id must match.
  auto run = [](bool rebuild_every_step) {
    System s = makeSystem(sandLaw(), 5e-5, 0.3);
    addSqueezedLattice(s, 6, 1e-4, 0.002, 0.002, 0.3, 21);
    addBoxWalls(s, latticeSide(6, 1e-4, 0.002), 1e6, 0.475);
    s.walls()[5].velocity = Eigen::Vector3d(0.02, 0, -0.05);  // a shearing, descending lid
    s.setTimeStep(1e-8);
    for (int k = 0; k < 3000; ++k) {
      if (rebuild_every_step && k % 7 == 0) s.invalidateNeighbours();
      s.step();
    }
    std::vector<double> by_id(3 * s.particles().size());
    for (std::size_t i = 0; i < s.particles().size(); ++i)
      for (int c = 0; c < 3; ++c)
        by_id[3 * static_cast<std::size_t>(s.particles().ids()[i]) + static_cast<std::size_t>(c)] = netForce(s, i)[c];
    return std::pair{by_id, coordination(s).contacts};
  };
  const auto [plain, contacts] = run(false);
  const auto [rebuilt, contacts_rebuilt] = run(true);
  EXPECT_GT(contacts, 20u);
  EXPECT_EQ(contacts, contacts_rebuilt);
  double max_force = 0.0, max_diff = 0.0;
  for (std::size_t k = 0; k < plain.size(); ++k) {
    max_force = std::max(max_force, std::abs(plain[k]));
    max_diff = std::max(max_diff, std::abs(plain[k] - rebuilt[k]));
  }
  // Rebuilds change only the order in which a particle's contacts are summed.
  EXPECT_LT(max_diff, 1e-9 * max_force);
}

TEST(History, FlipsSignWhenAPairSwapsOrder) {
  // A heavy sphere slides over a fixed one across a cell boundary, with the
  // lists rebuilt every step: sorted by cell, the pair's order swaps on the
  // way; unsorted it never does. Forces must not notice.
  auto run = [](bool sort_by_cell, int& order_changes) {
    SystemParams sp;
    sp.skin = 5e-5;
    sp.sort_by_cell = sort_by_cell;
    System s(linearSpringLaw(sandLaw(10.0)), sp);
    const double r = 1e-4, overlap = 1e-6, u = 1e-2, z0 = 1e-5;
    s.addParticle(
        {Eigen::Vector3d(-1.5e-6, 0, z0 + 2 * r - overlap), r, 1e12, Eigen::Vector3d(u, 0, 0), flag::kRotationLocked});
    s.addParticle({Eigen::Vector3d(-1e-6, 0, z0), r, 1e12, Eigen::Vector3d::Zero(), flag::kFixed});
    // Two far anchors pin the grid, so the cell boundary stays put.
    s.addParticle({Eigen::Vector3d(-1e-3, -1e-3, -1e-3), r, 1e12});
    s.addParticle({Eigen::Vector3d(1e-3, 1e-3, 1e-3), r, 1e12});
    s.setTimeStep(1e-7);
    std::vector<double> fx;
    int last = -1;
    order_changes = 0;
    for (int k = 0; k < 3000; ++k) {
      s.invalidateNeighbours();
      s.step();
      const ParticleStore& p = s.particles();
      const int order = indexOfId(p, 0) < indexOfId(p, 1);
      order_changes += last >= 0 && order != last;
      last = order;
      fx.push_back(netForce(s, indexOfId(p, 0)).x());
    }
    return fx;
  };
  int flips_sorted = 0, flips_unsorted = 0;
  const std::vector<double> sorted = run(true, flips_sorted);
  const std::vector<double> unsorted = run(false, flips_unsorted);
  ASSERT_GE(flips_sorted, 1) << "the test must swap the pair's order";
  EXPECT_EQ(flips_unsorted, 0);
  double largest = 0.0;
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    largest = std::max(largest, std::abs(sorted[k]));
    EXPECT_EQ(sorted[k], unsorted[k]) << "step " << k;
  }
  EXPECT_GT(largest, 0.0);
}

TEST(Spin, CounterRotatingGearsFeelNoFrictionAndCoRotatingOnesDo) {
  // Two touching spheres spinning about z: opposite spins make their surfaces
  // move together at the contact (no slip); equal spins make them slip.
  auto tangentialForce = [](double spin_b) {
    System s = makeSystem(sandLaw(0.5));
    const double r = 1e-4;
    s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d::Zero(), flag::kFixed});
    s.addParticle({Eigen::Vector3d(2 * r - 1e-6, 0, 0), r, kDensity, Eigen::Vector3d::Zero(), flag::kFixed});
    s.particles().setAngularVelocity(0, Eigen::Vector3d(0, 0, 100.0));
    s.particles().setAngularVelocity(1, Eigen::Vector3d(0, 0, spin_b));
    s.setTimeStep(1e-8);
    s.step();  // fixed particles keep their place; the contact sees one step of spin
    return std::pair{netForce(s, 0).y(), pairTorque(s, 0).z()};
  };
  const auto [gear_fy, gear_tz] = tangentialForce(-100.0);
  EXPECT_NEAR(gear_fy, 0.0, 1e-15);
  const auto [slip_fy, slip_tz] = tangentialForce(100.0);
  // Sphere 0's surface moves +y at the contact, sphere 1's -y: friction drags 0 towards -y.
  EXPECT_LT(slip_fy, 0.0);
  EXPECT_LT(slip_tz, 0.0);  // and brakes its spin
  EXPECT_NEAR(slip_tz, 1e-4 * slip_fy, 1e-12 * std::abs(slip_tz));
}

TEST(Spin, ASphereSlidingOnAFloorEndsRollingAtFiveSevenths) {
  // Friction turns sliding into rolling: a solid sphere then moves at 5/7 of
  // its initial speed, with w r = v.
  const double r = 1e-4, v0 = 0.01, g = 9.81, kw = 1e6;
  System s = makeSystem(sandLaw(), 5e-5, 0.0);
  s.setGravity(Eigen::Vector3d(0, 0, -g));
  s.addWall(Wall::plane("floor", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(kw, 0.5));
  const double m = sphereMass(r, kDensity);
  const double k = 4 * kModulus * r * kw / (4 * kModulus * r + kw);
  s.addParticle({Eigen::Vector3d(0, 0, r - m * g / k), r, kDensity, Eigen::Vector3d(v0, 0, 0)});
  s.setTimeStep(2e-8);
  const double rolling_time = 2 * v0 / (7 * 0.5 * g);
  s.run(static_cast<std::uint64_t>(1.5 * rolling_time / 2e-8));
  const double v = s.particles().vel(0)[0];
  EXPECT_NEAR(v, 5.0 / 7.0 * v0, 0.01 * v0);
  EXPECT_NEAR(s.particles().angVel(1)[0] * r, v, 0.01 * v0);
}
