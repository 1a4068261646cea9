// Small builders shared by the engine tests.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact_laws.h"
#include "random.h"
#include "system.h"

namespace dem::testing {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDensity = 2500.0;  // kg/m^3, quartz as in SPEC.md
inline constexpr double kModulus = 2.0e9;   // Pa, Ec of SPEC.md

inline LinearSpringParams sandLaw(double friction = 0.475) {
  LinearSpringParams p;
  p.modulus = kModulus;
  p.normal_to_shear_ratio = 1.0;
  p.friction = friction;
  return p;
}

inline System makeSystem(const LinearSpringParams& law, double skin = 5e-5, double local_damping = 0.0) {
  SystemParams sp;
  sp.skin = skin;
  sp.local_damping = local_damping;
  return System(linearSpringLaw(law), sp);
}

// n spheres with radii uniform in [r_min, 2 r_min], centres uniform in a box
// (overlaps allowed: for geometry tests, not dynamics).
inline void addRandomCloud(System& s, std::size_t n, double r_min, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                           std::uint64_t seed) {
  Random rng(seed);
  for (std::size_t k = 0; k < n; ++k) {
    NewParticle p;
    for (int c = 0; c < 3; ++c) p.position[c] = rng.uniform(lo[c], hi[c]);
    p.radius = rng.uniform(r_min, 2.0 * r_min);
    p.density = kDensity;
    s.addParticle(p);
  }
}

// Spheres on a simple cubic lattice of pitch 2 r (1 - squeeze), radii
// r (1 +/- spread), random velocities up to `speed`: a packing whose
// neighbours overlap slightly, so it is busy with contacts from the first step.
inline void addSqueezedLattice(System& s, int per_side, double r, double squeeze, double spread, double speed,
                               std::uint64_t seed) {
  Random rng(seed);
  const double pitch = 2.0 * r * (1.0 - squeeze);
  for (int a = 0; a < per_side; ++a)
    for (int b = 0; b < per_side; ++b)
      for (int c = 0; c < per_side; ++c) {
        NewParticle p;
        p.radius = r * (1.0 + rng.uniform(-spread, spread));
        p.position = Eigen::Vector3d((a + 0.5) * pitch, (b + 0.5) * pitch, (c + 0.5) * pitch);
        for (int q = 0; q < 3; ++q) p.velocity[q] = rng.uniform(-speed, speed);
        p.density = kDensity;
        s.addParticle(p);
      }
}

inline double latticeSide(int per_side, double r, double squeeze) { return per_side * 2.0 * r * (1.0 - squeeze); }

// Six walls around [0, L]^3, inward normals.
inline void addBoxWalls(System& s, double L, double stiffness, double friction) {
  const Eigen::Vector3d o = Eigen::Vector3d::Zero(), top(L, L, L);
  s.addWall(Wall::plane("x-", o, Eigen::Vector3d::UnitX()).withMaterial(stiffness, friction));
  s.addWall(Wall::plane("x+", top, -Eigen::Vector3d::UnitX()).withMaterial(stiffness, friction));
  s.addWall(Wall::plane("y-", o, Eigen::Vector3d::UnitY()).withMaterial(stiffness, friction));
  s.addWall(Wall::plane("y+", top, -Eigen::Vector3d::UnitY()).withMaterial(stiffness, friction));
  s.addWall(Wall::plane("z-", o, Eigen::Vector3d::UnitZ()).withMaterial(stiffness, friction));
  s.addWall(Wall::plane("z+", top, -Eigen::Vector3d::UnitZ()).withMaterial(stiffness, friction));
}

// The busy packing of the determinism test: 1,728 spheres at up to 0.5 m/s
// in a box whose lid descends at 1 m/s and slides at 0.2 m/s, dt = 10 ns.
inline void addBusyBox(System& s) {
  const int per_side = 12;
  const double r = 1e-4, squeeze = 0.002;
  addSqueezedLattice(s, per_side, r, squeeze, 0.002, 0.5, 99);
  addBoxWalls(s, latticeSide(per_side, r, squeeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -1.0);
  s.setTimeStep(1e-8);
}

// Every particle column, one after another: the bits two runs must share.
inline std::vector<double> particleColumns(const System& s) {
  std::vector<double> state;
  for (std::size_t c = 0; c < ParticleStore::kArrayCount; ++c) {
    const auto& col = s.particles().rawArray(c);
    state.insert(state.end(), col.begin(), col.end());
  }
  return state;
}

inline std::size_t indexOfId(const ParticleStore& p, std::int64_t id) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.ids()[i] == id) return i;
  throw std::out_of_range("no particle has id " + std::to_string(id));
}

}  // namespace dem::testing
