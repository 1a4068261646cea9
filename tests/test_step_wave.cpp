// Waves of steps (step_wave.h): the bits of the steps one at a time, with
// the lists updated inside waves, moving walls, and a wave's refusals.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <string>
#include <vector>

#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

// A gas of 4,096 spheres (eight blocks, so that the fronts trail each other
// by the blocks their pairs reach) at up to 2 m/s, their gaps 0.4 radii at
// the start, in a box whose lid comes down at 0.5 m/s: the force list is
// refreshed every few tens of steps and the candidates searched every few hundred.
System gasInABox(System::WaveSchedule schedule) {
  SystemParams sp;
  sp.skin = 2e-5;
  System s(linearSpringLaw(sandLaw()), sp);
  const double r = 1e-4, squeeze = -0.2;
  addSqueezedLattice(s, 16, r, squeeze, 0.1, 2.0, 5);
  addBoxWalls(s, latticeSide(16, r, squeeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.0, 0.0, -0.5);
  s.setTimeStep(1e-8);
  s.setWaveSchedule(schedule);
  return s;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(StepWave, GivesTheBitsOfTheStepsOneAtATime) {
  System one = gasInABox(System::WaveSchedule::Never);
  System waves = gasInABox(System::WaveSchedule::Always);
  // 3001: whole waves and a step left over; the order checks (every 500
  // steps) fall inside some waves' spans, which then run one step at a time.
  one.run(3001);
  waves.run(3001);
  EXPECT_EQ(one.waveCount(), 0u);
  EXPECT_GT(waves.waveCount(), 900u);
  EXPECT_GT(waves.updatesInWaves(), 10u) << "the gas should update its lists inside waves";
  EXPECT_TRUE(sameBits(particleColumns(one), particleColumns(waves)));
  EXPECT_EQ(one.stepCount(), waves.stepCount());
  EXPECT_EQ(one.time(), waves.time());
  for (std::size_t w = 0; w < one.walls().size(); ++w) {
    EXPECT_EQ(one.walls()[w].origin, waves.walls()[w].origin) << one.walls()[w].name;
    EXPECT_EQ(one.walls()[w].force, waves.walls()[w].force) << one.walls()[w].name;
  }
}

// The lists a wave leaves hold for the steps after it one at a time, and
// the checkpointed state is the same: a run that alternates gives the bits.
TEST(StepWave, WavesAndSingleStepsMixFreely) {
  System one = gasInABox(System::WaveSchedule::Never);
  System mixed = gasInABox(System::WaveSchedule::Always);
  one.run(1200);
  for (int k = 0; k < 100; ++k) {
    mixed.run(7);  // two waves and a step
    mixed.step();
    mixed.run(4);
  }
  EXPECT_GT(mixed.waveCount(), 0u);
  EXPECT_TRUE(sameBits(particleColumns(one), particleColumns(mixed)));
}

// From kWavesFromParticles on a team of one, waves by default; on two
// threads none, and the same bits.
TEST(StepWave, ALargeSystemOnOneThreadRunsInWaves) {
  const int threads = omp_get_max_threads();
  const auto large = [] {
    SystemParams sp;
    sp.skin = 2e-5;
    System s(linearSpringLaw(sandLaw()), sp);
    addSqueezedLattice(s, 51, 1e-4, 0.002, 0.05, 0.5, 3);  // 132,651 spheres
    addBoxWalls(s, latticeSide(51, 1e-4, 0.002), 1e6, 0.475);
    s.setTimeStep(1e-8);
    return s;
  };
  System on_one = large(), on_two = large();
  ASSERT_GE(on_one.particles().size(), System::kWavesFromParticles);
  omp_set_num_threads(1);
  on_one.run(9);
  omp_set_num_threads(2);
  on_two.run(9);
  omp_set_num_threads(threads);
  EXPECT_EQ(on_one.waveCount(), 3u);
  EXPECT_EQ(on_two.waveCount(), 0u);
  EXPECT_TRUE(sameBits(particleColumns(on_one), particleColumns(on_two)));
}

// A wave needs a fixed step and slow walls; otherwise run steps one at a time.
TEST(StepWave, AnAutomaticStepOrAFastWallRunsOneStepAtATime) {
  System automatic = gasInABox(System::WaveSchedule::Always);
  automatic.useAutomaticTimeStep(0.2);
  automatic.run(30);
  EXPECT_EQ(automatic.waveCount(), 0u);
  System fast_lid = gasInABox(System::WaveSchedule::Always);
  fast_lid.walls()[5].velocity = Eigen::Vector3d(0.0, 0.0, -100.0);  // 1 um a step: a twentieth of the skin
  fast_lid.run(30);
  EXPECT_EQ(fast_lid.waveCount(), 0u);
  EXPECT_EQ(fast_lid.stepCount(), 30u);
}

// A particle that leaves a touching partner farther behind than the skin
// in one step would take the pair's force out of the lists while the
// partner has yet to gather it: the wave says so instead.
TEST(StepWave, AParticleFasterThanTheSkinIsAnError) {
  SystemParams sp;
  sp.skin = 2e-6;
  System s(linearSpringLaw(sandLaw()), sp);
  NewParticle a, b;
  a.radius = b.radius = 1e-4;
  a.density = b.density = kDensity;
  a.position = Eigen::Vector3d(0.0, 0.0, 0.0);
  b.position = Eigen::Vector3d(1.99e-4, 0.0, 0.0);
  b.velocity = Eigen::Vector3d(100.0, 0.0, 0.0);  // 10 um a step, five skins
  s.addParticle(a);
  s.addParticle(b);
  s.setTimeStep(1e-7);
  s.setWaveSchedule(System::WaveSchedule::Always);
  try {
    s.run(3);
    FAIL() << "the wave should refuse";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("farther than the neighbour skin"), std::string::npos) << e.what();
  }
}
