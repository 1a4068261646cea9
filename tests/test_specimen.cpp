// Specimen generation: size distributions, radius expansion, loosening.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>

#include "apparatus.h"
#include "measurements.h"
#include "protocol_support.h"
#include "specimen.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

TEST(SizeDistribution, UniformByNumberHasTheUniformMean) {
  const auto d = SizeDistribution::uniformByNumber(1.25e-4, 2.5e-4);
  Random rng(4);
  double sum = 0.0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const double r = d.sample(rng);
    ASSERT_GE(r, 1.25e-4);
    ASSERT_LE(r, 2.5e-4);
    sum += r;
  }
  EXPECT_NEAR(sum / n, 1.875e-4, 0.005 * 1.875e-4);
}

TEST(SizeDistribution, UniformByVolumeSpreadsVolumeEvenly) {
  // Half the volume lies below the middle radius.
  const double a = 1e-4, b = 3e-4;
  const auto d = SizeDistribution::uniformByVolume(a, b);
  Random rng(5);
  double below = 0.0, total = 0.0;
  for (int k = 0; k < 400000; ++k) {
    const double r = d.sample(rng);
    const double v = r * r * r;
    total += v;
    if (r < 0.5 * (a + b)) below += v;
  }
  EXPECT_NEAR(below / total, 0.5, 0.01);
}

TEST(SizeDistribution, GradingCurveReproducesItsPassingFractions) {
  // 30 % of the mass finer than 0.3 mm, all finer than 0.6 mm.
  const auto d = SizeDistribution::grading({0.2e-3, 0.3e-3, 0.6e-3}, {0.0, 0.3, 1.0});
  Random rng(6);
  double fine = 0.0, total = 0.0;
  for (int k = 0; k < 400000; ++k) {
    const double r = d.sample(rng);
    const double v = r * r * r;
    total += v;
    if (2 * r < 0.3e-3) fine += v;
  }
  EXPECT_NEAR(fine / total, 0.3, 0.01);
  EXPECT_THROW(SizeDistribution::grading({0.3e-3, 0.2e-3}, {0.0, 1.0}), std::invalid_argument);
}

namespace {
System growInCylinder(std::uint64_t seed, double target_porosity, SpecimenReport& report) {
  System s = makeSystem(sandLaw(0.1), 2e-5, 0.7);
  s.setMassScale(1e3);
  const TriaxialCell cell = TriaxialCell::build(s, 1.5e-3, 3.0e-3, {1e6, 0.0}, {1e6, 0.0});
  report = growSpecimen(s, cell.specimenRegion(s), quickGrowth(target_porosity, seed, 20, 100, 6000));
  return s;
}
}  // namespace

TEST(Specimen, RadiusExpansionMeetsTheTargetPorosity) {
  SpecimenReport report;
  System s = growInCylinder(11, 0.40, report);
  EXPECT_GT(report.particles, 500u);
  EXPECT_NEAR(report.porosity, 0.40, 0.002);
  EXPECT_GT(report.mechanical_coordination, 3.0);  // a jammed, load-bearing packing
  EXPECT_NEAR(report.fabric.trace(), 1.0, 1e-12);
  // Grown in a cylinder: no direction of the horizontal plane is preferred.
  EXPECT_NEAR(report.fabric(0, 0), report.fabric(1, 1), 0.05);
  // Every sphere stayed inside the cell, and the specimen is handed over at
  // rest: what motion growth leaves (spins from the rough walls above all,
  // which local damping never takes from a sphere without a torque) is not
  // the specimen's.
  const ParticleStore& p = s.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_LT(std::hypot(p.pos(0)[i], p.pos(1)[i]), 1.5e-3);
    EXPECT_GT(p.pos(2)[i], 0.0);
    EXPECT_LT(p.pos(2)[i], 3.0e-3);
    EXPECT_EQ(p.velocity(i), Eigen::Vector3d::Zero()) << i;
    EXPECT_EQ(p.angularVelocity(i), Eigen::Vector3d::Zero()) << i;
  }
}

TEST(Specimen, SameSeedSameSpecimenOnAnyThreadCount) {
  SpecimenReport a, b;
  omp_set_num_threads(1);
  const System one = growInCylinder(12, 0.42, a);
  omp_set_num_threads(2);
  const System two = growInCylinder(12, 0.42, b);
  omp_set_num_threads(omp_get_num_procs());
  ASSERT_EQ(one.particles().size(), two.particles().size());
  const auto &a_records = one.particles().rawArray(0), &b_records = two.particles().rawArray(0);
  ASSERT_EQ(a_records.size(), b_records.size());
  EXPECT_EQ(std::memcmp(a_records.data(), b_records.data(), a_records.size() * sizeof(double)), 0);
  EXPECT_EQ(a.porosity, b.porosity);
}

TEST(Specimen, LooseningByDeletionReachesTheTarget) {
  SpecimenReport report;
  System s = growInCylinder(13, 0.40, report);
  const Region region = Region::cylinder(0, 0, 1.5e-3, 0, 3.0e-3);
  const std::size_t deleted = loosenByDeletion(s, region, 0.43, 99);
  EXPECT_GT(deleted, 0u);
  const double n = porosity(s, region);
  EXPECT_GE(n, 0.43);
  EXPECT_LT(n, 0.43 + 0.002);
  EXPECT_EQ(s.particles().size(), report.particles - deleted);
}
