// Drained triaxial compression on quick specimens (about a thousand spheres).
#include <gtest/gtest.h>

#include <algorithm>

#include "apparatus.h"
#include "measurements.h"
#include "protocol_support.h"
#include "specimen.h"
#include "test_support.h"
#include "triaxial.h"

using namespace dem;
using namespace dem::testing;

namespace {

struct Result {
  std::vector<TriaxialSample> samples;
  double porosity_after_consolidation = 0.0;
  // At the end of consolidation: the walls' stresses and the specimen's own
  // Love-Weber stress (compression positive), Pa.
  double wall_axial = 0.0, wall_lateral = 0.0;
  Eigen::Matrix3d love_weber = Eigen::Matrix3d::Zero();
};

// Grown with growth_friction to the target porosity, consolidated at 100 kPa
// with the same friction, sheared with mu = 0.5. In so small a cell the walls
// loosen a fifth of the volume, so the targets sit above bulk values: 0.42 is
// dense here (grown nearly frictionless), 0.47 loose (grown with mu = 0.5).
Result runTriaxial(double growth_friction, double target_porosity, double final_strain) {
  System s = makeSystem(sandLaw(growth_friction), 2e-5, 0.7);
  s.setMassScale(1e4);
  const TriaxialCell cell = TriaxialCell::build(s, 1.5e-3, 3.0e-3, {1e6, 0.0}, {1e6, 0.0});
  growSpecimen(s, cell.specimenRegion(s), quickGrowth(target_porosity, 17));
  TriaxialParams t;
  t.confining_stress = 100e3;
  t.axial_strain_rate = 0.4;  // 1/s: inertial number about 2e-3 with this mass scaling
  t.final_axial_strain = final_strain;
  t.max_inertial_number = 2e-3;
  t.record_every = 400;
  t.servo_relaxation = 0.5;
  t.consolidation_unbalanced = 2e-2;
  t.max_consolidation_steps = 300000;
  TriaxialTest test(s, cell, t);
  test.consolidate();
  Result r;
  r.porosity_after_consolidation = test.sample().porosity;
  r.wall_axial = test.axialStress();
  r.wall_lateral = test.lateralStress();
  r.love_weber = averageStress(s, cell.specimenRegion(s));
  s.setLaw(linearSpringLaw(sandLaw(0.5)));
  r.samples = test.shear();
  return r;
}

double peakDeviator(const std::vector<TriaxialSample>& s) {
  double q = 0.0;
  for (const auto& x : s) q = std::max(q, x.deviator);
  return q;
}

// Mean deviator over the last quarter of the samples, Pa.
double residualDeviator(const std::vector<TriaxialSample>& s) {
  const std::size_t from = s.size() - s.size() / 4;
  double sum = 0.0;
  for (std::size_t k = from; k < s.size(); ++k) sum += s[k].deviator;
  return sum / static_cast<double>(s.size() - from);
}

}  // namespace

TEST(Triaxial, RefusesAShearThatIsNotQuasiStatic) {
  System s = makeSystem(sandLaw(0.3), 2e-5, 0.7);
  const TriaxialCell cell = TriaxialCell::build(s, 1.5e-3, 3.0e-3, {1e6, 0.0}, {1e6, 0.0});
  growSpecimen(s, cell.specimenRegion(s), quickGrowth(0.42, 1, 5, 50, 200));
  TriaxialParams t;
  t.axial_strain_rate = 1e4;  // 1/s: far too fast without mass scaling
  try {
    TriaxialTest test(s, cell, t);
    FAIL() << "a shear at I >> 1e-3 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("inertial number"), std::string::npos) << e.what();
  }
  t.axial_strain_rate = 1e-3;
  EXPECT_NO_THROW(TriaxialTest(s, cell, t));
}

TEST(Triaxial, DenseSpecimenIsStrongerAndDilatesALooseOneContracts) {
  const Result dense = runTriaxial(0.05, 0.42, 0.08);
  const Result loose = runTriaxial(0.5, 0.47, 0.08);
  ASSERT_GT(dense.samples.size(), 5u);
  ASSERT_GT(loose.samples.size(), 5u);
  EXPECT_LT(dense.porosity_after_consolidation, loose.porosity_after_consolidation - 0.03);

  // At equilibrium the walls carry what the contacts inside carry: the
  // specimen's Love-Weber stress equals the wall stresses within 5 %.
  for (const Result* r : {&dense, &loose}) {
    EXPECT_NEAR(r->love_weber(2, 2), r->wall_axial, 0.05 * r->wall_axial);
    EXPECT_NEAR(0.5 * (r->love_weber(0, 0) + r->love_weber(1, 1)), r->wall_lateral, 0.05 * r->wall_lateral);
  }

  // Both start from the isotropic state.
  EXPECT_NEAR(dense.samples.front().deviator, 0.0, 5e3);
  EXPECT_NEAR(loose.samples.front().sigma_lateral, 100e3, 2e3);

  // The lateral servo holds sigma_3 through shear.
  for (const auto& x : dense.samples) EXPECT_NEAR(x.sigma_lateral, 100e3, 5e3) << x.axial_strain;

  // Dense: stronger than the critical state, and dilating. The loose
  // specimen hardens towards the critical state, so its residual stands in
  // for it. A thousand spheres carry a deviator that scatters by +-5 % from
  // sample to sample, so a residual is the mean of the last quarter of the
  // samples. Whether the dense one has softened by 8 % strain depends on the
  // realisation: in one particle order its peak is 1.13 times its residual,
  // in another 1.07, where it still dilates at a steady rate. So the test
  // does not ask for softening.
  const double dense_peak = peakDeviator(dense.samples);
  const double loose_residual = residualDeviator(loose.samples);
  EXPECT_GT(dense_peak, 1.4 * loose_residual);
  EXPECT_LT(dense.samples.back().volumetric_strain, -0.01);
  // Loose: contracts, and has no marked peak above where it ends.
  EXPECT_GT(loose.samples.back().volumetric_strain, 0.005);
  EXPECT_LT(peakDeviator(loose.samples), 1.25 * loose_residual);
}
