// Static and cyclic simple shear on consolidated quick specimens (slow suite).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "apparatus.h"
#include "protocol_support.h"
#include "simple_shear.h"
#include "specimen.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {
// A quick NGI specimen: about 650 spheres in six rings, grown nearly
// frictionless to a medium density, sheared with mu = 0.5 and half the
// rotations locked (the study's interlocking).
struct NgiSpecimen {
  System system = makeSystem(sandLaw(0.1), 2e-5, 0.7);
  NgiStack stack;
};

NgiSpecimen growNgiSpecimen(std::uint64_t seed = 23) {
  NgiSpecimen s;
  s.system.setMassScale(1e4);
  s.stack = NgiStack::build(s.system, 2.0e-3, 1.5e-3, 6, {1e6, 0.5}, {1e6, 0.0});
  growSpecimen(s.system, s.stack.specimenRegion(s.system), quickGrowth(0.46, seed));
  s.system.setLaw(linearSpringLaw(sandLaw(0.5)));
  return s;
}

SimpleShearParams quickShear() {
  SimpleShearParams p;
  p.max_inertial_number = 2e-3;
  p.locked_fraction = 0.5;
  return p;
}
}  // namespace

TEST(SimpleShearSlow, StaticShearHoldsTheVerticalStress) {
  NgiSpecimen s = growNgiSpecimen();
  SimpleShearParams p = quickShear();
  p.vertical_stress = 50e3;
  p.shear_strain_rate = 0.1;  // 1/s: inertial number about 7e-4 with this mass scaling
  p.final_shear_strain = 0.10;
  // A servo correcting the whole error each step: at 0.8 the largest slip
  // events of so small a specimen took a sampling interval's mean 1.0 % off.
  p.servo_relaxation = 1.0;
  p.record_every = 1000;
  SimpleShearTest test(s.system, s.stack, p);
  test.consolidate();
  const auto samples = test.shearStatic();
  ASSERT_GT(samples.size(), 10u);
  // The servo holds sigma_v within 1 % over every sampling interval (1000
  // steps; 0.3 % at worst here), the instantaneous value within 5 %.
  for (std::size_t k = 1; k < samples.size(); ++k) {
    EXPECT_NEAR(samples[k].vertical_stress_mean, 50e3, 0.01 * 50e3) << "strain " << samples[k].shear_strain;
    EXPECT_NEAR(samples[k].vertical_stress, 50e3, 0.05 * 50e3) << "strain " << samples[k].shear_strain;
  }
  EXPECT_NEAR(samples.back().shear_strain, 0.10, 0.01);
  EXPECT_GT(samples.back().shear_stress, 0.05 * 50e3);  // the caps carry shear
}

// A strict consolidation ends at rest with the caps fixed and the case's
// share of rotations locked: held on for another 20,000 steps the vertical
// stress hardly moves, so a later drop in constant-volume cycling is the
// cycling's. Three specimens, and the middle drift of the three within
// 0.3 %: the hold ends when two 1000-step means differ by less than 1e-4 of
// the target, and one realisation in six tried still creeps after that
// (0.65 % in 20,000 steps, seed 23), where the others drift by 0.001-0.012 %.
// A consolidation that stopped at the servo's equilibrium (no hold) drifted
// by 0.9 % on the seed-23 specimen when this test was written.
TEST(SimpleShearSlow, StrictConsolidationEndsAtRestWithTheCapsFixed) {
  std::vector<double> drifts;
  for (const std::uint64_t seed : {23u, 5u, 7u}) {
    NgiSpecimen s = growNgiSpecimen(seed);
    SimpleShearParams p = quickShear();
    p.vertical_stress = 100e3;
    SimpleShearTest test(s.system, s.stack, p);
    test.consolidate();
    const double height = s.stack.specimenHeight(s.system);
    const double sigma_end = test.verticalStress();
    EXPECT_NEAR(sigma_end, 100e3, p.hold_tolerance * 100e3) << seed;
    // The holds at constant height lock the case's share of rotations (the
    // study's loading phase starts when the caps are fixed).
    const ParticleStore& particles = s.system.particles();
    std::size_t locked = 0;
    for (std::size_t i = 0; i < particles.size(); ++i)
      if (particles.flags()[i] & flag::kRotationLocked) ++locked;
    EXPECT_NEAR(double(locked) / double(particles.size()), p.locked_fraction, 0.06) << seed;
    for (int k = 0; k < 20000; ++k) s.system.step();  // the caps stay where they are: no servo
    EXPECT_EQ(s.stack.specimenHeight(s.system), height) << seed;
    drifts.push_back(std::abs(test.verticalStress() / sigma_end - 1.0));
  }
  std::sort(drifts.begin(), drifts.end());
  EXPECT_LT(drifts[1], 0.003) << drifts[0] << " " << drifts[1] << " " << drifts[2];
}

TEST(SimpleShearSlow, CyclicConstantVolumeBuildsPorePressureWithCyclesAndAmplitude) {
  NgiSpecimen s = growNgiSpecimen();
  SimpleShearParams p = quickShear();
  p.vertical_stress = 100e3;
  // Three cycles, and a stop above the 95 % the large amplitude nears in the
  // third, so both runs complete every cycle and can be compared one by one.
  p.max_cycles = 3;
  p.stop_pore_pressure_ratio = 0.99;
  p.record_every = 1000;
  SimpleShearTest(s.system, s.stack, p).consolidate();
  auto cycle = [&](double amplitude, double frequency) {
    System copy = s.system;  // the same consolidated specimen for each amplitude
    SimpleShearParams q = p;
    q.cyclic_strain_amplitude = amplitude;
    q.frequency = frequency;  // Hz: each run at an inertial number near 1.5e-3
    SimpleShearTest test(copy, s.stack, q);
    test.consolidate();  // already at 100 kPa and at rest: returns at the first check
    const double height = s.stack.specimenHeight(copy);
    CyclicResult r = test.shearCyclic();
    EXPECT_EQ(s.stack.specimenHeight(copy), height) << "constant volume: the caps must not move";
    return r;
  };
  const CyclicResult large = cycle(0.003, 17.0);
  const CyclicResult small = cycle(0.001, 50.0);
  ASSERT_EQ(large.peak_ue_per_cycle.size(), 3u);
  ASSERT_EQ(small.peak_ue_per_cycle.size(), 3u);
  for (std::size_t k = 1; k < 3; ++k) {
    EXPECT_GT(large.peak_ue_per_cycle[k], large.peak_ue_per_cycle[k - 1]);
    EXPECT_GT(small.peak_ue_per_cycle[k], small.peak_ue_per_cycle[k - 1]);
    EXPECT_GT(large.peak_ue_per_cycle[k], small.peak_ue_per_cycle[k]);
  }
  EXPECT_GT(small.peak_ue_per_cycle.front(), 0.02);
}
