#include "measurements.h"

#include <cmath>
#include <vector>

#include "parallel.h"

namespace dem {

void requireCurrentLists(const System& system);

namespace {

bool carriesForce(const PairList& pairs, std::size_t k) { return pairs.carriesForce(k); }
bool carriesForce(const WallContactList& wc, std::size_t e) { return wc.stiffness[e] != 0.0; }

Eigen::Vector3d pairForceOnFirst(const PairList& pairs, std::size_t k) { return pairs.forceOnFirst(k); }

}  // namespace

namespace detail {

double latticeInsideFraction(const Region& region, const Eigen::Vector3d& c, double r) {
  constexpr int m = kInsideLattice;
  const double h = 2.0 * r / m;
  int in_sphere = 0, in_both = 0;
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      for (int e = 0; e < m; ++e) {
        const Eigen::Vector3d off(-r + (a + 0.5) * h, -r + (b + 0.5) * h, -r + (e + 0.5) * h);
        if (off.squaredNorm() > r * r) continue;
        ++in_sphere;
        if (region.contains(c + off)) ++in_both;
      }
  return static_cast<double>(in_both) / in_sphere;
}

namespace {
// The lattice's points lie at odd multiples of r / m from the centre along
// each axis (m even); the farthest of those inside the sphere, squared, in
// units of (r / m)^2.
static_assert(kInsideLattice % 2 == 0, "the lattice's points lie at odd multiples of r / m only for an even m");
constexpr int latticeReachSquared() {
  int best = 0;
  for (int a = 1; a < kInsideLattice; a += 2)
    for (int b = 1; b < kInsideLattice; b += 2)
      for (int e = 1; e < kInsideLattice; e += 2) {
        const int s = a * a + b * b + e * e;
        if (s <= kInsideLattice * kInsideLattice && s > best) best = s;
      }
  return best;
}
static_assert(kInsideLattice != 24 || latticeReachSquared() == 21 * 21 + 11 * 11 + 3 * 3);
}  // namespace

double insideFraction(const Region& region, const Eigen::Vector3d& c, double r) {
  const double sd = region.signedDistance(c);
  // A centre farther from the boundary than the lattice reaches (0.9957 r)
  // has every lattice point on its own side: the lattice's answer, without
  // the lattice. Spheres pressed against a wall lie just there (inside by r
  // less an overlap far below 0.4 % of r), and took most of a triaxial test's
  // time when they went through it. The margin, about 5e-10 r, covers the
  // rounding of the lattice points' coordinates while those stay below about
  // 1e6 r (a lab specimen's are within a few hundred radii of the origin).
  constexpr double kReachSquared =
      static_cast<double>(latticeReachSquared()) / (kInsideLattice * kInsideLattice);  // in r^2
  if (sd * sd > kReachSquared * (1.0 + 1e-9) * r * r) return sd < 0.0 ? 1.0 : 0.0;
  return latticeInsideFraction(region, c, r);
}

}  // namespace detail

void requireCurrentLists(const System& system) {
  if (!system.neighboursCurrent())
    throw std::logic_error("measurement on stale neighbour lists: call computeForces() or step() first");
}

// For the measurements that read the pair forces of the last step.
void requirePairForces(const System& system) {
  requireCurrentLists(system);
  if (!system.pairForcesCurrent())
    throw std::logic_error(
        "measurement of pair forces the last step did not keep (System::PairForces::WhenAsked): call "
        "keepPairForcesOfNextStep() before that step, or computeForces()");
}

Eigen::Matrix3d averageStress(const System& system, const Region& region) {
  requirePairForces(system);
  const ParticleStore& p = system.particles();
  const PairList& pairs = system.pairs();
  const WallContactList& wc = system.wallContacts();
  const auto& walls = system.walls();
  const std::size_t n = p.size();
  if (pairs.row_start.size() != n + 1) return Eigen::Matrix3d::Zero();
  const auto r = p.radius();

  Eigen::Matrix3d sum = reduceBlocks(
      n, Eigen::Matrix3d(Eigen::Matrix3d::Zero()),
      [&](std::size_t begin, std::size_t end) {
        Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
        for (std::size_t i = begin; i < end; ++i) {
          const Eigen::Vector3d xi = p.position(i);
          if (!region.contains(xi)) continue;
          // Branch from the centre to the contact point, which sits at the
          // middle of the overlap; the force is the one on particle i.
          auto addPair = [&](std::size_t k, std::size_t j, double sign) {
            if (!carriesForce(pairs, k)) return;
            const Eigen::Vector3d d = p.position(j) - xi;
            const double dist = d.norm();
            const double overlap = r[i] + r[j] - dist;
            const Eigen::Vector3d branch = (r[i] - 0.5 * overlap) * d / dist;
            acc += branch * (sign * pairForceOnFirst(pairs, k)).transpose();
          };
          for (std::int32_t k = pairs.row_start[i]; k < pairs.row_start[i + 1]; ++k)
            addPair(static_cast<std::size_t>(k), static_cast<std::size_t>(pairs.second[static_cast<std::size_t>(k)]),
                    1.0);
          for (std::int32_t s = pairs.partner_start[i]; s < pairs.partner_start[i + 1]; ++s) {
            const std::size_t k = static_cast<std::size_t>(pairs.partner_slot[static_cast<std::size_t>(s)]);
            addPair(k, static_cast<std::size_t>(pairs.first[k]), -1.0);
          }
          for (std::int32_t k = wc.row_start[i]; k < wc.row_start[i + 1]; ++k) {
            const std::size_t e = static_cast<std::size_t>(k);
            if (!carriesForce(wc, e)) continue;
            const WallGap gap = wallGap(walls[static_cast<std::size_t>(wc.wall[e])], xi, r[i], 0.0);
            const Eigen::Vector3d on_particle(-wc.force[0][e], -wc.force[1][e], -wc.force[2][e]);
            acc += (gap.distance * gap.normal) * on_particle.transpose();
          }
        }
        return acc;
      },
      [](const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) -> Eigen::Matrix3d { return a + b; });
  return -sum / region.volume();
}

double porosity(const System& system, const Region& region) {
  const ParticleStore& p = system.particles();
  const auto r = p.radius();
  const double solid = reduceBlocks(
      p.size(), 0.0,
      [&](std::size_t begin, std::size_t end) {
        double v = 0.0;
        for (std::size_t i = begin; i < end; ++i)
          v += detail::insideFraction(region, p.position(i), r[i]) * (4.0 / 3.0) * 3.14159265358979323846 * r[i] *
               r[i] * r[i];
        return v;
      },
      [](double a, double b) { return a + b; });
  return 1.0 - solid / region.volume();
}

Coordination coordination(const System& system) {
  requirePairForces(system);
  const ParticleStore& p = system.particles();
  const PairList& pairs = system.pairs();
  const WallContactList& wc = system.wallContacts();
  const std::size_t n = p.size();
  Coordination out;
  if (n == 0 || pairs.row_start.size() != n + 1) return out;
  std::vector<int> count(n, 0);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!carriesForce(pairs, k)) continue;
    ++out.contacts;
    ++count[static_cast<std::size_t>(pairs.first[k])];
    ++count[static_cast<std::size_t>(pairs.second[k])];
  }
  for (std::size_t i = 0; i < n; ++i)
    for (std::int32_t k = wc.row_start[i]; k < wc.row_start[i + 1]; ++k)
      if (carriesForce(wc, static_cast<std::size_t>(k))) {
        ++out.wall_contacts;
        ++count[i];
      }
  std::size_t n0 = 0, n1 = 0, total = 0;
  for (int c : count) {
    n0 += c == 0;
    n1 += c == 1;
    total += static_cast<std::size_t>(c);
  }
  out.rattlers = n0 + n1;
  out.mean = 2.0 * static_cast<double>(out.contacts) / static_cast<double>(n);
  const std::size_t active = n - n0 - n1;
  out.mechanical = active > 0 ? static_cast<double>(total - n1) / static_cast<double>(active) : 0.0;
  return out;
}

Eigen::Matrix3d fabricTensor(const System& system) {
  requirePairForces(system);
  const ParticleStore& p = system.particles();
  const PairList& pairs = system.pairs();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  std::size_t contacts = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!carriesForce(pairs, k)) continue;
    const Eigen::Vector3d n =
        (p.position(static_cast<std::size_t>(pairs.second[k])) - p.position(static_cast<std::size_t>(pairs.first[k])))
            .normalized();
    sum += n * n.transpose();
    ++contacts;
  }
  return contacts > 0 ? Eigen::Matrix3d(sum / static_cast<double>(contacts)) : Eigen::Matrix3d::Zero();
}

double kineticEnergy(const System& system) {
  const ParticleStore& p = system.particles();
  return reduceBlocks(
      p.size(), 0.0,
      [&](std::size_t begin, std::size_t end) {
        double e = 0.0;
        for (std::size_t i = begin; i < end; ++i)
          e += 0.5 * p.velocity(i).squaredNorm() / p.invMass()[i] +
               0.5 * p.angularVelocity(i).squaredNorm() / p.invInertia()[i];
        return e;
      },
      [](double a, double b) { return a + b; });
}

Eigen::Vector3d netForce(const System& system, std::size_t i) {
  requirePairForces(system);
  const ParticleStore& p = system.particles();
  const Eigen::Vector3d body = p.mass()[i] * system.params().gravity;
  double f[3] = {body.x(), body.y(), body.z()}, arm[3] = {0.0, 0.0, 0.0};
  system.pairs().slots().accumulate(i, f, arm);
  // A wall contact records the force on the wall: the sphere's is its negative.
  const WallContactList& wc = system.wallContacts();
  for (std::int32_t e = wc.row_start[i]; e < wc.row_start[i + 1]; ++e)
    for (int c = 0; c < 3; ++c) f[c] += -wc.force[c][static_cast<std::size_t>(e)];
  return {f[0], f[1], f[2]};
}

Eigen::Vector3d pairTorque(const System& system, std::size_t i) {
  requirePairForces(system);
  double f[3] = {0.0, 0.0, 0.0}, arm[3] = {0.0, 0.0, 0.0};
  system.pairs().slots().accumulate(i, f, arm);
  return system.particles().radius()[i] * Eigen::Vector3d(arm[0], arm[1], arm[2]);
}

double unbalancedForceRatio(const System& system) {
  requirePairForces(system);
  const ParticleStore& p = system.particles();
  const PairList& pairs = system.pairs();
  const WallContactList& wc = system.wallContacts();
  const std::size_t n = p.size();
  if (n == 0) return 0.0;
  const double unbalanced = reduceBlocks(
      n, 0.0,
      [&](std::size_t begin, std::size_t end) {
        double s = 0.0;
        for (std::size_t i = begin; i < end; ++i) s += netForce(system, i).norm();
        return s;
      },
      [](double a, double b) { return a + b; });
  double contact_sum = 0.0;
  std::size_t contacts = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k)
    if (carriesForce(pairs, k)) {
      contact_sum += pairForceOnFirst(pairs, k).norm();
      ++contacts;
    }
  for (std::size_t e = 0; e < wc.size(); ++e)
    if (carriesForce(wc, e)) {
      contact_sum += Eigen::Vector3d(wc.force[0][e], wc.force[1][e], wc.force[2][e]).norm();
      ++contacts;
    }
  if (contacts == 0 || contact_sum == 0.0) return 0.0;
  return (unbalanced / static_cast<double>(n)) / (contact_sum / static_cast<double>(contacts));
}

}  // namespace dem
