// Waves of steps (step_wave.h): the bits of the steps one at a time, with
// the lists updated inside waves, moving walls, and a wave's refusals.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "state_stream.h"
#include "system_state.h"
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
  EXPECT_GT(waves.searchesInWaves(), 0u) << "and search for candidates inside some";
  EXPECT_TRUE(sameBits(particleColumns(one), particleColumns(waves)));
  EXPECT_EQ(one.stepCount(), waves.stepCount());
  EXPECT_EQ(one.time(), waves.time());
  for (std::size_t w = 0; w < one.walls().size(); ++w) {
    EXPECT_EQ(one.walls()[w].origin, waves.walls()[w].origin) << one.walls()[w].name;
    EXPECT_EQ(std::memcmp(one.walls()[w].force.data(), waves.walls()[w].force.data(), 3 * sizeof(double)), 0)
        << one.walls()[w].name;
  }
}

// The lists a wave leaves hold for the steps after it one at a time, and a
// checkpoint written after a wave resumes to the same bits: a run that
// alternates, and is saved and loaded halfway, gives the bits.
TEST(StepWave, WavesAndSingleStepsMixFreely) {
  System one = gasInABox(System::WaveSchedule::Never);
  System mixed = gasInABox(System::WaveSchedule::Always);
  one.run(1200);
  const auto alternate = [](System& s) {
    for (int k = 0; k < 50; ++k) {
      s.run(7);  // two waves and a step
      s.step();
      s.run(4);
    }
  };
  alternate(mixed);
  EXPECT_GT(mixed.waveCount(), 0u);
  std::ostringstream saved;
  StateWriter writer(saved);
  saveSystemState(mixed, writer);
  writer.finish();
  System resumed = gasInABox(System::WaveSchedule::Always);
  std::istringstream in(saved.str());
  StateReader reader(in, saved.str().size());
  loadSystemState(resumed, reader);
  reader.finish();
  alternate(resumed);
  EXPECT_GT(resumed.waveCount(), 0u);
  EXPECT_TRUE(sameBits(particleColumns(one), particleColumns(resumed)));
}

// From kWavesFromParticles in the layered order on a team of one, waves by
// default; on two threads or in the Morton order none, and the same bits.
TEST(StepWave, ALargeLayeredSystemOnOneThreadRunsInWaves) {
  const int threads = omp_get_max_threads();
  const auto large = [](bool layered) {
    SystemParams sp;
    sp.skin = 2e-5;
    sp.layered_cells = layered;
    System s(linearSpringLaw(sandLaw()), sp);
    addSqueezedLattice(s, 51, 1e-4, 0.002, 0.05, 0.5, 3);  // 132,651 spheres
    addBoxWalls(s, latticeSide(51, 1e-4, 0.002), 1e6, 0.475);
    s.setTimeStep(1e-8);
    return s;
  };
  System on_one = large(true), on_two = large(true), morton = large(false);
  ASSERT_GE(on_one.particles().size(), System::kWavesFromParticles);
  omp_set_num_threads(1);
  on_one.run(9);
  morton.run(9);
  omp_set_num_threads(2);
  on_two.run(9);
  omp_set_num_threads(threads);
  EXPECT_EQ(on_one.waveCount(), 3u);
  EXPECT_EQ(on_two.waveCount(), 0u);
  EXPECT_EQ(morton.waveCount(), 0u);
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

namespace {

// Spheres in their own order (no sort): c in block 0, a candidate of i in
// block 1, which touches j in block 2; the rest far apart. The lists are
// built by a first step, then i is sent away from j at `speed` (m/s; 0.1 us
// a step per m/s, the skin 2 um). In a wave front 0 computes the pair (i, j)
// and moves i; front 1's check of block 0 sees it, and the lists are
// searched while front 0 has yet to move j.
System pendingContact(double speed, System::WaveSchedule schedule, bool in_rings = false) {
  SystemParams sp;
  sp.skin = 2e-6;
  sp.sort_by_cell = false;
  System s(linearSpringLaw(sandLaw()), sp);
  const double r = 1e-4;
  const auto add = [&](const Eigen::Vector3d& at) {
    NewParticle p;
    p.radius = r;
    p.density = kDensity;
    p.position = at;
    s.addParticle(p);
  };
  std::size_t far = 0;
  const auto addFar = [&] { add(Eigen::Vector3d(0.01 + 1e-3 * static_cast<double>(far++), 0.01, 0.01)); };
  add(Eigen::Vector3d(0.0, 2.0 * r + 1e-6, 0.0));  // c
  while (s.particles().size() < 512) addFar();
  add(Eigen::Vector3d(0.0, 0.0, 0.0));  // i
  while (s.particles().size() < 1024) addFar();
  add(Eigen::Vector3d(-1.99 * r, 0.0, 0.0));  // j, touching i
  s.setTimeStep(1e-7);
  s.setWaveSchedule(schedule);
  if (in_rings) {  // the step before keeps its pair results in rings, not in the force list
    s.setStepSchedule(System::StepSchedule::Fused);
    s.setFarResultsForwarding(0, 64);
    s.setPairForcesKept(System::PairForces::WhenAsked);
    s.setResultRings(2048, 1);
  }
  s.step();
  s.particles().vel(0)[512] = speed;
  return s;
}

}  // namespace

// A particle that leaves a touching partner farther behind than the skin
// in one step takes the pair out of the lists while the partner has yet to
// gather its force: the wave says so.
TEST(StepWave, AParticleFasterThanTheSkinIsAnError) {
  System s = pendingContact(100.0, System::WaveSchedule::Always);  // 10 um a step, five skins
  try {
    s.run(3);
    FAIL() << "the wave should refuse";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("farther than the neighbour skin"), std::string::npos) << e.what();
  }
}

// The same with i moving less than the skin, the pair's force still to be
// gathered when the lists are searched: it stays, and the bits are those of
// the steps one at a time.
// Also after a step that kept its results in rings, which leaves older ones
// in the force list: the wave's fronts have written the pair's by then.
TEST(StepWave, ASearchInAWaveKeepsAContactStillToBeGathered) {
  for (const bool in_rings : {false, true}) {
    const auto pair = [in_rings](System::WaveSchedule schedule) {
      System s = pendingContact(12.0, schedule, in_rings);  // 1.2 um a step: past half the skin, within the skin
      EXPECT_EQ(s.pairForcesCurrent(), !in_rings);
      s.run(3);
      return s;
    };
    const System one = pair(System::WaveSchedule::Never), wave = pair(System::WaveSchedule::Always);
    EXPECT_EQ(wave.waveCount(), 1u) << "in rings: " << in_rings;
    EXPECT_GE(wave.searchesInWaves(), 1u) << "in rings: " << in_rings;
    EXPECT_TRUE(sameBits(particleColumns(one), particleColumns(wave))) << "in rings: " << in_rings;
  }
}
