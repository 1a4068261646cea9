// Contact laws as small evaluators. A law sees one contact's geometry and
// relative motion, updates that contact's history, and returns the force on
// particle i. The generic loops (pair_forces.h, particle_update.cpp) do all
// neighbour bookkeeping, so a new law (Hertz-Mindlin, rolling resistance)
// is a new evaluator, not a new loop. A law with an incremental tangential
// spring may also offer its pair force in two stages, rotateHistory and
// pairForceOnRotated, which the pair pass then runs as two loops.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dem {

// What every law is told about a contact.
struct ContactPoint {
  Eigen::Vector3d normal;        // unit, from particle i towards j (or the wall)
  double overlap;                // m, positive when in contact
  Eigen::Vector3d rel_velocity;  // m/s, velocity of j (or the wall) relative to i at the contact
  double radius_i;               // m
  double radius_j;               // m; a wall passes 0
  double effective_mass;         // kg, of the scaled (dynamic) masses
};

// The tangential history of a contact: the accumulated elastic shear
// displacement of j relative to i, in the tangent plane. It flips sign when the
// roles of i and j swap.
using ShearHistory = Eigen::Vector3d;

// Linear spring with a Coulomb slider ("soft contact", PFC3D 4 linear model).
//
// Stiffness follows the PFC3D 4 convention (Potyondy & Cundall 2004, eq. 2-3):
// a ball of radius R has normal stiffness kn = 4 Ec R, and two bodies in contact
// act as springs in series, Kn = kn1 kn2 / (kn1 + kn2); Ks = Kn / (kn/ks).
// A wall contributes its own normal stiffness in series with the ball's.
// With stiffness_mode Constant, every contact has Kn = constant_normal_stiffness
// and a wall contact Kn = the wall's stiffness (the benchmark decks' choice).
//
// Shear: incremental, Fs += Ks * dUs (Cundall & Strack 1979), with the stored
// displacement rotated into the current tangent plane at its old length, and
// capped at mu * Fn (sliding). Optional viscous dashpots in normal and shear,
// c = 2 beta sqrt(m_eff K); the normal force never becomes tensile.
struct LinearSpringParams {
  enum class StiffnessMode { Modulus, Constant };
  StiffnessMode stiffness_mode = StiffnessMode::Modulus;
  double modulus = 0.0;                    // Pa, Ec
  double constant_normal_stiffness = 0.0;  // N/m, used with StiffnessMode::Constant
  double normal_to_shear_ratio = 1.0;      // kn/ks, -
  double friction = 0.0;                   // particle-particle Coulomb coefficient, -
  double normal_damping_ratio = 0.0;       // beta_n, fraction of critical, -
  double shear_damping_ratio = 0.0;        // beta_s, -
};

// kViscous selects the variant with dashpots at compile time: without them the
// pair kernel saves a square root and two divisions per contact.
template <bool kViscous>
class LinearSpringCoulomb {
 public:
  static constexpr int kHistorySize = 3;
  using History = ShearHistory;

  explicit LinearSpringCoulomb(const LinearSpringParams& p)
      : p_(p),
        shear_factor_(1.0 / p.normal_to_shear_ratio),
        normal_dashpot_(2.0 * p.normal_damping_ratio),
        shear_dashpot_(2.0 * p.shear_damping_ratio * std::sqrt(shear_factor_)) {
    if (!kViscous && (p.normal_damping_ratio != 0.0 || p.shear_damping_ratio != 0.0))
      throw std::invalid_argument("LinearSpringCoulomb<false> has no dashpots: build the law with linearSpringLaw()");
  }

  const LinearSpringParams& params() const { return p_; }
  bool hasConstantStiffness() const { return p_.stiffness_mode == LinearSpringParams::StiffnessMode::Constant; }

  // Contact normal stiffness between two balls, N/m.
  [[gnu::always_inline]] double pairNormalStiffness(double ri, double rj) const {
    if (hasConstantStiffness()) return p_.constant_normal_stiffness;
    return 4.0 * p_.modulus * ri * rj / (ri + rj);
  }
  // Contact normal stiffness between a ball and a wall of stiffness kw, N/m.
  double wallNormalStiffness(double ri, double kw) const {
    if (hasConstantStiffness()) return kw;
    const double kb = 4.0 * p_.modulus * ri;
    return kb * kw / (kb + kw);
  }
  double shearStiffness(double kn) const { return kn * shear_factor_; }

  // Force on particle i from a ball j, updating the contact's shear history.
  [[gnu::always_inline]] Eigen::Vector3d pairForce(const ContactPoint& c, double dt, History& shear) const {
    rotateHistory(c, shear);
    return pairForceOnRotated(c, dt, shear);
  }
  // Force on particle i from a wall of stiffness kw and friction mu.
  [[gnu::always_inline]] Eigen::Vector3d wallForce(const ContactPoint& c, double kw, double mu, double dt,
                                                   History& shear) const {
    rotateHistory(c, shear);
    return force(c, wallNormalStiffness(c.radius_i, kw), mu, dt, shear);
  }

  // pairForce in two stages, for loops that run each stage over many
  // contacts before the next (pair_forces.h): first the stored displacement
  // rotated into today's tangent plane at its old length, then the force.
  [[gnu::always_inline]] static void rotateHistory(const ContactPoint& c, History& shear) {
    // sqrt(a / b) is taken as sqrt(a b) / b: the root and the reciprocal then
    // run side by side, not one after the other. The guard keeps 1 / b finite
    // (b below the smallest normal double means a zero displacement).
    const Eigen::Vector3d& n = c.normal;
    const double old_len2 = shear.squaredNorm();
    Eigen::Vector3d s = shear - shear.dot(n) * n;
    const double new_len2 = s.squaredNorm();
    const double inv_new_len2 = new_len2 >= kTiny ? 1.0 / new_len2 : 0.0;
    shear = s * (std::sqrt(old_len2 * new_len2) * inv_new_len2);
  }
  [[gnu::always_inline]] Eigen::Vector3d pairForceOnRotated(const ContactPoint& c, double dt, History& shear) const {
    return force(c, pairNormalStiffness(c.radius_i, c.radius_j), p_.friction, dt, shear);
  }

 private:
  static constexpr double kTiny = std::numeric_limits<double>::min();

  // From a history already rotated into today's tangent plane (rotateHistory).
  // Written with scalar selects only (no branches on vectors), so that the
  // pair loop if-converts and vectorises.
  [[gnu::always_inline]] Eigen::Vector3d force(const ContactPoint& c, double kn, double mu, double dt,
                                               History& shear) const {
    const Eigen::Vector3d& n = c.normal;
    const double ks = kn * shear_factor_;
    const double vn = c.rel_velocity.dot(n);  // > 0: separating
    const Eigen::Vector3d vt = c.rel_velocity - vn * n;

    // Dashpots: c = 2 beta sqrt(m K).
    const double root_mk = kViscous ? std::sqrt(c.effective_mass * kn) : 0.0;
    const double cn = normal_dashpot_ * root_mk;
    const double cs = shear_dashpot_ * root_mk;
    // Without dashpots no zero term: its multiply and subtraction are not free.
    const double fn = std::max(0.0, kViscous ? kn * c.overlap - cn * vn : kn * c.overlap);

    const Eigen::Vector3d s = shear + vt * dt;
    const Eigen::Vector3d ft = kViscous ? Eigen::Vector3d(ks * s + cs * vt) : Eigen::Vector3d(ks * s);
    // limit / |ft| as limit |ft| / |ft|^2, the root and the reciprocal side by side.
    const double ft_len2 = ft.squaredNorm();
    const double ft_len = std::sqrt(ft_len2);
    const double inv_ft_len2 = ft_len2 >= kTiny ? 1.0 / ft_len2 : 0.0;
    const double limit = mu * fn;
    const bool sliding = ft_len > limit;
    const double slip_scale = sliding ? limit * (ft_len * inv_ft_len2) : 1.0;
    const bool touching = c.overlap > 0.0;
    if constexpr (!kViscous) {
      // One scale for the force and the spring: the slider's while sliding
      // (ft = ks s, so the spring holds s scaled like ft), and 0 for a contact
      // not touching, which forgets its history and gives no force (its fn is
      // 0). Six multiplies a contact fewer than scaling each by a 0 or 1.
      const double scale = touching ? slip_scale : 0.0;
      shear = s * scale;
      return ft * scale - fn * n;
    } else {
      // While sliding the spring holds what the slider allows (the dashpot keeps its share).
      const Eigen::Vector3d ft_held = ft * slip_scale;
      const double inv_ks = 1.0 / ks;
      Eigen::Vector3d held;
      held.x() = sliding ? (ft_held.x() - cs * vt.x()) * inv_ks : s.x();
      held.y() = sliding ? (ft_held.y() - cs * vt.y()) * inv_ks : s.y();
      held.z() = sliding ? (ft_held.z() - cs * vt.z()) * inv_ks : s.z();
      const double touching_factor = touching ? 1.0 : 0.0;
      shear = touching_factor * held;
      return touching_factor * (ft_held - fn * n);
    }
  }

  LinearSpringParams p_;
  double shear_factor_;    // ks / kn
  double normal_dashpot_;  // cn / sqrt(m kn)
  double shear_dashpot_;   // cs / sqrt(m kn)
};

}  // namespace dem
