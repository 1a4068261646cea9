// The linear spring-slider law against analytic results.
#include <gtest/gtest.h>

#include <cstring>

#include "measurements.h"
#include "pair_forces.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

// Two spheres on the x axis, the second at `distance` from the first.
System twoSpheres(const LinearSpringParams& law, double r1, double r2, double distance, double density = kDensity) {
  System s = makeSystem(law);
  s.addParticle({Eigen::Vector3d::Zero(), r1, density});
  s.addParticle({Eigen::Vector3d(distance, 0, 0), r2, density});
  return s;
}

Eigen::Vector3d forceOnId(const System& s, std::int64_t id) {
  const std::size_t i = indexOfId(s.particles(), id);
  return netForce(s, i);
}

}  // namespace

TEST(ContactLaw, HeadOnForceIsContactStiffnessTimesOverlap) {
  const double r1 = 2.0e-4, r2 = 1.5e-4, overlap = 3.0e-7;
  System s = twoSpheres(sandLaw(), r1, r2, r1 + r2 - overlap);
  s.computeForces();
  // PFC3D 4: ball stiffness 4 Ec R, two balls in series.
  const double kn = (4 * kModulus * r1) * (4 * kModulus * r2) / (4 * kModulus * r1 + 4 * kModulus * r2);
  const Eigen::Vector3d f0 = forceOnId(s, 0), f1 = forceOnId(s, 1);
  EXPECT_NEAR(f0.x(), -kn * overlap, 1e-12 * kn * overlap);
  EXPECT_NEAR(f1.x(), kn * overlap, 1e-12 * kn * overlap);
  EXPECT_EQ(f0.y(), 0.0);
  EXPECT_EQ(f0.z(), 0.0);
}

TEST(ContactLaw, SeparatedSpheresFeelNothing) {
  System s = twoSpheres(sandLaw(), 1e-4, 1e-4, 2.0e-4 + 1e-9);
  s.computeForces();
  EXPECT_EQ(forceOnId(s, 0).norm(), 0.0);
  EXPECT_EQ(coordination(s).contacts, 0u);
}

// A pair still in the force list but not touching forgets its shear spring
// and gives no force. The pair below is so nearly touching, and approaching,
// that with dashpots kn overlap - cn vn > 0: the dashpot must not act before
// the contact. (Without dashpots the slider's cap, mu fn = 0, zeroes the
// spring as well.) Touching again, the spring starts from that step's own
// slip, and the shear force is ks u dt plus the shear dashpot's cs u.
template <class Law>
void expectASeparatedPairForgetsItsShear(const Law& law) {
  const double dt = 1e-7, u = 1e-3;  // s, m/s
  ContactPoint c;
  c.normal = Eigen::Vector3d(0, 0, 1);
  c.radius_i = c.radius_j = 1e-4;
  c.effective_mass = 1e-8;
  c.overlap = -1e-11;
  c.rel_velocity = Eigen::Vector3d(u, 0, -u);  // sliding and approaching
  const double kn = law.pairNormalStiffness(c.radius_i, c.radius_j), ks = law.shearStiffness(kn);
  const double cn = 2.0 * law.params().normal_damping_ratio * std::sqrt(c.effective_mass * kn);
  const double cs = 2.0 * law.params().shear_damping_ratio * std::sqrt(c.effective_mass * ks);
  if (cn > 0.0) {
    ASSERT_GT(kn * c.overlap + cn * u, 0.0) << "the dashpot alone would push the pair apart";
  }
  typename Law::History h(2e-8, -1e-8, 0.0);
  Eigen::Vector3d f = law.pairForce(c, dt, h);
  EXPECT_EQ(f.norm(), 0.0);
  EXPECT_EQ(h.norm(), 0.0);
  c.overlap = 1e-7;
  c.rel_velocity = Eigen::Vector3d(u, 0, 0);
  f = law.pairForce(c, dt, h);
  EXPECT_NEAR(h.x(), u * dt, 1e-12 * u * dt);
  EXPECT_EQ(h.y(), 0.0);
  const double expected = ks * u * dt + cs * u;  // N, sticking: far below mu kn overlap
  EXPECT_NEAR(f.x(), expected, 1e-9 * expected);
}

TEST(ContactLaw, APairNotTouchingForgetsItsShearAndGivesNoForce) {
  expectASeparatedPairForgetsItsShear(LinearSpringCoulomb<false>(sandLaw()));
  LinearSpringParams viscous = sandLaw();
  viscous.normal_damping_ratio = viscous.shear_damping_ratio = 0.3;
  expectASeparatedPairForgetsItsShear(LinearSpringCoulomb<true>(viscous));
}

TEST(ContactLaw, ShearForceGrowsWithStiffnessThenSlidesAtMuFn) {
  // Very heavy spheres, so the contact barely changes their motion: the upper
  // one slides over the lower at constant speed u.
  const double r = 1e-4, overlap = 1e-7, u = 1e-3, mu = 0.475, dt = 1e-7;
  LinearSpringParams law = sandLaw(mu);
  System s = makeSystem(law);
  s.addParticle({Eigen::Vector3d::Zero(), r, 1e12, Eigen::Vector3d::Zero(), flag::kRotationLocked});
  s.addParticle({Eigen::Vector3d(0, 0, 2 * r - overlap), r, 1e12, Eigen::Vector3d(u, 0, 0), flag::kRotationLocked});
  s.setTimeStep(dt);
  const double kn = 2 * kModulus * r, ks = kn;
  const double fn = kn * overlap;
  const int slip_step = static_cast<int>(mu * fn / (ks * u * dt));
  for (int step = 1; step <= 2 * slip_step; ++step) {
    // The step's forces belong to the positions it started from.
    const ParticleStore& p = s.particles();
    const Eigen::Vector3d n = (p.position(indexOfId(p, 1)) - p.position(indexOfId(p, 0))).normalized();
    s.step();
    const Eigen::Vector3d f = forceOnId(s, 0);  // force on the lower sphere
    const double f_normal = -f.dot(n);
    const double ft = (f + f_normal * n).norm();
    if (step < slip_step - 5) {
      EXPECT_NEAR(ft, ks * u * step * dt, 2e-3 * ks * u * step * dt) << "step " << step;
    } else if (step > slip_step + 5) {
      EXPECT_NEAR(ft, mu * f_normal, 1e-9 * fn) << "step " << step;
      EXPECT_GT(f.x(), 0.0);  // dragged along with the upper sphere
    }
  }
}

TEST(ContactLaw, UndampedCollisionConservesEnergy) {
  const double r = 1e-4, v = 0.1;
  LinearSpringParams law = sandLaw(0.0);
  System s = makeSystem(law);
  s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d(v, 0, 0)});
  s.addParticle({Eigen::Vector3d(2 * r + 1e-9, 0, 0), r, kDensity, Eigen::Vector3d(-v, 0, 0)});
  const double m = sphereMass(r, kDensity), kn = 2 * kModulus * r;
  const double contact_time = kPi * std::sqrt(0.5 * m / kn);
  s.setTimeStep(contact_time / 2000);
  const double e0 = kineticEnergy(s);
  s.run(2600);
  ASSERT_LT(s.particles().velocity(indexOfId(s.particles(), 0)).x(), 0.0) << "the spheres did not bounce";
  EXPECT_EQ(coordination(s).contacts, 0u);
  EXPECT_NEAR(kineticEnergy(s), e0, 1e-6 * e0);
}

TEST(ContactLaw, ViscousDampingGivesTheLinearDashpotRestitution) {
  const double r = 1e-4, v = 0.1, beta = 0.1;
  LinearSpringParams law = sandLaw(0.0);
  law.normal_damping_ratio = beta;
  System s = makeSystem(law);
  s.addParticle({Eigen::Vector3d::Zero(), r, kDensity, Eigen::Vector3d(v, 0, 0)});
  s.addParticle({Eigen::Vector3d(2 * r + 1e-9, 0, 0), r, kDensity, Eigen::Vector3d(-v, 0, 0)});
  const double m = sphereMass(r, kDensity), kn = 2 * kModulus * r;
  s.setTimeStep(kPi * std::sqrt(0.5 * m / kn) / 2000);
  s.run(3000);
  const double v_out = s.particles().velocity(indexOfId(s.particles(), 1)).x();
  // e = exp(-pi beta / sqrt(1 - beta^2)) for a linear spring-dashpot; the no-tension
  // cut-off ends the contact a little early, which raises e by well under 3 %.
  const double e_linear = std::exp(-kPi * beta / std::sqrt(1 - beta * beta));
  EXPECT_NEAR(v_out / v, e_linear, 0.03 * e_linear);
  EXPECT_GT(v_out / v, e_linear);
}

TEST(ContactLaw, ShearHistoryFollowsTheRotatingTangentPlane) {
  // A stick contact whose normal turns: the stored shear keeps its length and
  // lies in the new tangent plane.
  LinearSpringCoulomb<false> law(sandLaw(10.0));
  LinearSpringCoulomb<false>::History shear(1e-8, 0, 0);
  ContactPoint c;
  const double angle = 0.3;
  c.normal = Eigen::Vector3d(std::sin(angle), 0, std::cos(angle));
  c.overlap = 1e-7;
  c.rel_velocity.setZero();
  c.radius_i = c.radius_j = 1e-4;
  c.effective_mass = 1e-8;
  law.pairForce(c, 1e-7, shear);
  EXPECT_NEAR(shear.dot(c.normal), 0.0, 1e-22);
  EXPECT_NEAR(shear.norm(), 1e-8, 1e-20);
}

// The law takes its square roots' reciprocals as root / square, guarded: where a
// square falls below the smallest normal double its reciprocal would be
// infinite, and zero times infinity a NaN that spreads through the packing.
TEST(ContactLaw, DegenerateGeometryGivesFiniteForces) {
  const double r = 1e-4, dt = 1e-8;
  const LinearSpringParams params = sandLaw();
  LinearSpringCoulomb<false> law(params);
  const double kn = law.pairNormalStiffness(r, r), ks = law.shearStiffness(kn);
  ContactPoint c;
  c.normal = Eigen::Vector3d(0, 0, 1);
  c.radius_i = c.radius_j = r;
  c.effective_mass = 1e-8;

  // A separated pair whose tangential spring force squared is subnormal: no slip limit, a tiny force.
  c.overlap = -1e-6;
  c.rel_velocity = Eigen::Vector3d(1e-156 / (ks * dt), 0, 0);
  ShearHistory h = ShearHistory::Zero();
  Eigen::Vector3d f = law.pairForce(c, dt, h);
  EXPECT_TRUE(f.allFinite() && h.allFinite()) << f.transpose() << " / " << h.transpose();

  // A touching pair whose stored displacement is so small that its square is subnormal.
  c.overlap = 1e-7;
  c.rel_velocity.setZero();
  h = ShearHistory(1e-158, 0, 0);
  f = law.pairForce(c, dt, h);
  EXPECT_TRUE(f.allFinite() && h.allFinite()) << f.transpose() << " / " << h.transpose();
  EXPECT_NEAR(f.z(), -kn * c.overlap, 1e-12 * kn * c.overlap);

  // Coincident centres through the pair pass: no normal, so no normal force, but finite.
  System s = twoSpheres(params, r, r, 0.0);
  s.computeForces();
  EXPECT_TRUE(forceOnId(s, 0).allFinite() && forceOnId(s, 1).allFinite()) << forceOnId(s, 0).transpose();
}

// The pair pass reads each pair's two records whole and unpacks them four
// pairs at a time (pair_forces.h). Every slot of a list longer than one chunk,
// whose length is no multiple of four, must get the force the law gives for
// its own two particles, built here field by field.
TEST(ContactLaw, EverySlotOfALongListGetsTheForceOfItsOwnPair) {
  System s = makeSystem(sandLaw());
  addSqueezedLattice(s, 7, 1e-4, 0.01, 0.05, 1e-3, 11);
  Random rng(12);
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    s.particles().setAngularVelocity(i, {rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-10, 10)});
  s.updateNeighbours();
  const double dt = 2e-8;  // s: relative velocities turn into shear in one step
  const auto& law = std::get<LinearSpringCoulomb<false>>(s.law());
  computePairForces(law, s.particles(), s.mutablePairs(), dt);  // every history starts at zero
  const PairList& pairs = s.pairs();
  const ParticleStore& p = s.particles();
  ASSERT_GT(pairs.size(), 3u * 64u);
  ASSERT_NE(pairs.size() % 4, 0u);
  int touching = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(pairs.first[k]), j = static_cast<std::size_t>(pairs.second[k]);
    const Eigen::Vector3d d = p.position(j) - p.position(i);
    ContactPoint c;
    c.normal = d.normalized();
    c.overlap = p.radius()[i] + p.radius()[j] - d.norm();
    const Eigen::Vector3d spin = p.radius()[i] * p.angularVelocity(i) + p.radius()[j] * p.angularVelocity(j);
    c.rel_velocity = p.velocity(j) - p.velocity(i) - spin.cross(c.normal);
    c.radius_i = p.radius()[i];
    c.radius_j = p.radius()[j];
    c.effective_mass = 1.0 / (p.invMass()[i] + p.invMass()[j]);
    ShearHistory h = ShearHistory::Zero();
    const Eigen::Vector3d expected = law.pairForce(c, dt, h);
    touching += c.overlap > 0.0;
    const double scale = 1e-12 * expected.norm() + 1e-30;
    for (int q = 0; q < 3; ++q) EXPECT_NEAR(pairs.result[k].force[q], expected[q], scale) << "slot " << k;
    const Eigen::Vector3d arm = c.normal.cross(expected);
    for (int q = 0; q < 3; ++q) EXPECT_NEAR(pairs.result[k].arm[q], arm[q], scale) << "slot " << k;
  }
  EXPECT_GT(touching, 100);
}

// A slot's force and history must not depend on where the range of slots it
// is computed in starts: the two-pass step cuts the list into blocks of slots,
// the fused step (fused_step.h) at its particle blocks' rows, and both must
// give the same bits. A slot lands in a vector lane or in a loop's scalar
// remainder depending on the cut, and the two must round alike.
TEST(ContactLaw, ASlotGetsTheSameBitsWhereverItsRangeStarts) {
  System s = makeSystem(sandLaw());
  addSqueezedLattice(s, 7, 1e-4, 0.01, 0.05, 1e-3, 11);
  Random rng(13);
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    s.particles().setVelocity(i, {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)});
    s.particles().setAngularVelocity(i, {rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-100, 100)});
  }
  s.updateNeighbours();
  const auto& law = std::get<LinearSpringCoulomb<false>>(s.law());
  // A few passes grow the histories, so that they rotate and some slide.
  for (int pass = 0; pass < 5; ++pass) computePairForces(law, s.particles(), s.mutablePairs(), 1e-6);
  PairList whole = s.pairs(), cut = s.pairs();
  const double dt = 1e-6;  // s
  computePairForces(law, s.particles(), whole, dt);
  const auto v = detail::pairKernelView<3>(s.particles(), cut);
  const std::size_t n = cut.size();
  ASSERT_GT(n, 300u);
  // Cuts of every length from 1 to 12 slots, then the rest in one range.
  std::size_t begin = 0;
  for (std::size_t length = 1; length <= 12; ++length) {
    detail::pairBlock(law, v, dt, begin, begin + length);
    begin += length;
  }
  detail::pairBlock(law, v, dt, begin, n);
  int carrying = 0, with_history = 0;
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_EQ(0, std::memcmp(&whole.result[k], &cut.result[k], sizeof(PairResult))) << "slot " << k;
    for (std::size_t q = 0; q < 3; ++q)
      EXPECT_EQ(0, std::memcmp(&whole.history[q][k], &cut.history[q][k], sizeof(double))) << "slot " << k;
    carrying += whole.carriesForce(k);
    with_history += whole.history[0][k] != 0.0;
  }
  EXPECT_GT(carrying, 100) << "the slots should carry force";
  EXPECT_GT(with_history, 100) << "the histories should have grown";
}
