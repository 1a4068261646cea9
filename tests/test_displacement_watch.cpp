// The displacement watch (displacement_watch.h): steps that only bound the
// particles' displacement since the force list's refresh leave every refresh
// and cell search on the step where measuring at every step puts it, and so
// every bit; the bound is never below the displacement.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <sstream>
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

// Each particle's position by its id (a cell search reorders the particles).
std::vector<Eigen::Vector3d> positionsById(const System& s) {
  const ParticleStore& p = s.particles();
  std::vector<Eigen::Vector3d> x(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) x.at(static_cast<std::size_t>(p.ids()[i])) = p.position(i);
  return x;
}

}  // namespace

TEST(DisplacementWatch, RefreshesAndSearchesFallWhereMeasuringEveryStepPutsThem) {
  System every = busyBox(Watch::EveryStep), bounded = busyBox(Watch::Bounded);
  stepTogether(every, bounded, 1500);
  // A kick: the last step's move no longer predicts the next one's, and a
  // bound that looks stale must be measured before anything is decided.
  every.particles().scaleMotion(8.0), bounded.particles().scaleMotion(8.0);
  stepTogether(every, bounded, 500);
  EXPECT_GT(every.refreshCount(), 10u);
  EXPECT_GT(every.rebuildCount(), 1u);
  EXPECT_EQ(every.displacementMeasures(), every.stepCount());
  EXPECT_LT(bounded.displacementMeasures(), bounded.stepCount() / 4) << "most steps should only bound it";
  expectSameBits(particleColumns(every), particleColumns(bounded));
}

// Against the positions where the lists were last built or refreshed (taken
// before the step that built them), to the rounding of the single-precision
// offsets the measure itself works from.
TEST(DisplacementWatch, TheBoundIsNeverBelowTheDisplacement) {
  System s = busyBox(Watch::Bounded);
  const double slack = 4.0 * BuildPositions::kOffsetRounding * s.params().skin;
  std::vector<Eigen::Vector3d> at_refresh;
  std::uint64_t lists = 0;
  double tightest = 1e300;  // the least bound / displacement seen
  for (int k = 0; k < 2000; ++k) {
    if (k == 1200) s.particles().scaleMotion(8.0);
    const std::vector<Eigen::Vector3d> before = positionsById(s);
    s.step();
    if (s.rebuildCount() + s.refreshCount() != lists) {
      lists = s.rebuildCount() + s.refreshCount();
      at_refresh = before;
    }
    const std::vector<Eigen::Vector3d> now = positionsById(s);
    double largest2 = 0.0;
    for (std::size_t id = 0; id < now.size(); ++id)
      largest2 = std::max(largest2, (now[id] - at_refresh[id]).squaredNorm());
    const double bound = std::sqrt(s.displacementBound2());
    ASSERT_LE(std::sqrt(largest2), bound + slack) << "step " << s.stepCount();
    if (largest2 > 0.0) tightest = std::min(tightest, bound / std::sqrt(largest2));
  }
  EXPECT_GT(s.refreshCount(), 10u);
  EXPECT_LT(tightest, 1.1) << "the bound should come near the displacement when measured";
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
