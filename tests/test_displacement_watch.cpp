// The displacement watch (displacement_watch.h): steps that only bound the
// particles' displacement since the force list's refresh leave every refresh
// and cell search on the step where measuring at every step puts it, and so
// every bit; the bound is never below the measure.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <sstream>
#include <utility>
#include <vector>

#include "particle_update.h"
#include "state_stream.h"
#include "system_state.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

using Watch = System::DisplacementWatch;

// The busy box (test_support.h) with a 20 um skin, sorted at each cell search.
System busyBox(Watch watch) {
  SystemParams sp;
  sp.skin = 2e-5;
  sp.local_damping = 0.7;
  System s(linearSpringLaw(sandLaw()), sp);
  addBusyBox(s);
  s.setDisplacementWatch(watch);
  return s;
}

// Steps both `steps` times, expecting their cell searches and refreshes on the same steps.
void stepTogether(System& a, System& b, int steps) {
  for (int k = 0; k < steps; ++k) {
    a.step(), b.step();
    ASSERT_EQ(a.rebuildCount(), b.rebuildCount()) << "step " << a.stepCount();
    ASSERT_EQ(a.refreshCount(), b.refreshCount()) << "step " << a.stepCount();
  }
}

void expectSameBits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

}  // namespace

// On one and two threads, fused and in two passes.
TEST(DisplacementWatch, RefreshesAndSearchesFallWhereMeasuringEveryStepPutsThem) {
  for (const int threads : {1, 2})
    for (const auto schedule : {System::StepSchedule::Fused, System::StepSchedule::TwoPasses}) {
      SCOPED_TRACE(::testing::Message() << threads << " threads, schedule " << static_cast<int>(schedule));
      omp_set_num_threads(threads);
      System every = busyBox(Watch::EveryStep), bounded = busyBox(Watch::Bounded);
      every.setStepSchedule(schedule), bounded.setStepSchedule(schedule);
      stepTogether(every, bounded, 1500);
      // A longer step, then a sudden pull: the last step's move no longer
      // predicts the next one's, and a bound that looks stale must be
      // measured before anything is decided.
      every.setTimeStep(3e-8), bounded.setTimeStep(3e-8);
      stepTogether(every, bounded, 200);
      every.setGravity({0.0, 0.0, -3e7}), bounded.setGravity({0.0, 0.0, -3e7});
      stepTogether(every, bounded, 300);
      EXPECT_GT(every.refreshCount(), 10u);
      EXPECT_GT(every.rebuildCount(), 1u);
      EXPECT_EQ(every.displacementMeasures(), every.stepCount());
      EXPECT_LT(bounded.displacementMeasures(), bounded.stepCount() / 4) << "most steps should only bound it";
      expectSameBits(particleColumns(every), particleColumns(bounded));
    }
  omp_set_num_threads(omp_get_num_procs());
}

// The bound is never below what a measure gives, with no slack: single
// spheres in flight, whose offsets at each refresh round in single precision
// (the bound must allow for that) and one of which passes x = 0 far from its
// search position (where the measure's own difference rounds), and the busy box.
TEST(DisplacementWatch, TheBoundIsNeverBelowTheMeasure) {
  const auto sphere = [](Watch watch, const Eigen::Vector3d& at, const Eigen::Vector3d& velocity) {
    SystemParams sp;
    sp.skin = 2e-5;
    System s(linearSpringLaw(sandLaw()), sp);
    s.addParticle({at, 1e-4, kDensity, velocity});
    s.setTimeStep(1e-8);
    s.setDisplacementWatch(watch);
    return s;
  };
  std::vector<std::pair<System, System>> runs;
  runs.emplace_back(sphere(Watch::EveryStep, {1.0001e-3, 0.37e-3, 0.51e-3}, {1.0, 0.0, 0.0}),
                    sphere(Watch::Bounded, {1.0001e-3, 0.37e-3, 0.51e-3}, {1.0, 0.0, 0.0}));
  runs.emplace_back(sphere(Watch::EveryStep, {-9e-6, 0.37e-3, 0.51e-3}, {1.0, 0.3, 0.0}),
                    sphere(Watch::Bounded, {-9e-6, 0.37e-3, 0.51e-3}, {1.0, 0.3, 0.0}));
  runs.emplace_back(busyBox(Watch::EveryStep), busyBox(Watch::Bounded));
  for (auto& [every, bounded] : runs)
    for (int k = 0; k < 2000; ++k) {
      every.step(), bounded.step();
      ASSERT_GE(bounded.displacementBound2(), every.displacementBound2()) << "step " << k;
      ASSERT_EQ(bounded.refreshCount(), every.refreshCount()) << "step " << k;
    }
  EXPECT_GT(runs[0].first.refreshCount(), 20u);
}

// A sphere moved by hand without invalidateNeighbours (which the interface
// asks for): the step after is measured, as every step was before the watch.
TEST(DisplacementWatch, ASphereMovedByHandIsMeasured) {
  System every = busyBox(Watch::EveryStep), bounded = busyBox(Watch::Bounded);
  stepTogether(every, bounded, 300);
  for (System* s : {&every, &bounded}) {
    ParticleStore& p = s->particles();
    p.setPosition(7, p.position(7) + Eigen::Vector3d(7.5e-7, 0.0, 0.0));  // 1.5 times half the gap
  }
  stepTogether(every, bounded, 300);
  expectSameBits(particleColumns(every), particleColumns(bounded));
}

// A sphere rocked to and fro by a gravity that changes sign: its bound grows
// with every move while it hardly moves, and a step after one that did not
// move it predicts no move. A pull that then moves it four times as far as
// before takes the bound past the force list's limit while the sphere is far
// within it: the bound is measured, and the list is not refreshed.
TEST(DisplacementWatch, ABoundThatLooksStaleIsMeasuredFirst) {
  const double skin = 2e-5, dt = 1e-8, move = 1e-8;                                 // m, s, m a rocking step
  const double limit = 0.5 * 0.05 * skin - BuildPositions::kOffsetRounding * skin;  // half the gap, m
  const auto sphere = [&](Watch watch) {
    SystemParams sp;
    sp.skin = skin;
    System s(linearSpringLaw(sandLaw()), sp);
    s.addParticle({Eigen::Vector3d(1e-3, 1e-3, 1e-3), 1e-4, kDensity, Eigen::Vector3d::Zero()});
    s.setTimeStep(dt);
    s.setDisplacementWatch(watch);
    return s;
  };
  System every = sphere(Watch::EveryStep), bounded = sphere(Watch::Bounded);
  const double rock = move / (dt * dt);            // m/s^2: 1 m/s gained or lost a step
  const double signs[4] = {1.0, -1.0, -1.0, 1.0};  // velocity 1, 0, -1, 0 m/s: the sphere goes and comes back
  bool pulled = false;
  for (int k = 0; k < 400 && !pulled; ++k) {
    const bool at_rest = k % 2 == 0 && k > 0;  // the last step did not move it
    const double bound = std::sqrt(bounded.displacementBound2());
    pulled = at_rest && bound > limit - 3.0 * move && bound < limit - 0.5 * move;
    const double g = pulled ? 4.0 * move / (dt * dt) : signs[k % 4] * rock;
    every.setGravity({g, 0.0, 0.0}), bounded.setGravity({g, 0.0, 0.0});
    every.step(), bounded.step();
    ASSERT_EQ(every.refreshCount(), bounded.refreshCount()) << "step " << k;
  }
  ASSERT_TRUE(pulled) << "the bound never came near the limit";
  EXPECT_GT(std::sqrt(bounded.displacementBound2()), limit) << "the pull should take the bound past the limit";
  const std::uint64_t refreshes = every.refreshCount();
  every.setGravity(Eigen::Vector3d::Zero()), bounded.setGravity(Eigen::Vector3d::Zero());
  every.step(), bounded.step();
  EXPECT_EQ(every.refreshCount(), refreshes) << "the sphere is within the limit";
  EXPECT_EQ(bounded.refreshCount(), refreshes);
}

// The watch's own variables are not saved: a loaded system takes its
// displacement as a bound and measures it first, and goes on with the bits,
// the refreshes and the searches of the run that never stopped.
TEST(DisplacementWatch, ALoadedSystemGoesOnWithTheBitsOfOneThatNeverStopped) {
  System original = busyBox(Watch::Bounded);
  original.run(700);
  std::ostringstream out;
  StateWriter w(out);
  saveSystemState(original, w);
  w.finish();
  const std::string bytes = out.str();
  System loaded = busyBox(Watch::Bounded);
  std::istringstream in(bytes);
  StateReader r(in, bytes.size());
  loadSystemState(loaded, r);
  r.finish();
  stepTogether(original, loaded, 1300);
  EXPECT_GT(original.refreshCount(), 10u);
  expectSameBits(particleColumns(original), particleColumns(loaded));
}
