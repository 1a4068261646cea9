// Structure-of-arrays particle storage: one 64-byte aligned array per field
// component, laid out as declared in particle_fields.h.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "aligned_vector.h"
#include "particle_fields.h"

namespace dem {

// Mass (kg) of a sphere of radius m and density kg/m^3, and its moment of inertia (kg m^2).
inline double sphereMass(double radius, double density) {
  return density * (4.0 / 3.0) * 3.14159265358979323846 * radius * radius * radius;
}

inline double sphereInertia(double mass, double radius) { return 0.4 * mass * radius * radius; }

// What it takes to create one particle. Derived fields (mass, inertia and
// their inverses) come from radius and density.
struct NewParticle {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double radius = 0.0;   // m
  double density = 0.0;  // kg/m^3
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  std::uint32_t flags = 0;
};

class ParticleStore {
 public:
  std::size_t size() const { return ids_.size(); }

  // Appends a particle and returns its index. Its id is one more than any id
  // ever issued, so ids stay unique after deletions.
  std::size_t add(const NewParticle& p, double mass_scale = 1.0);

  // Gives back storage beyond the particles held when it is more than a
  // sixteenth of them (particles are added one at a time, so the columns
  // grow by doubling).
  void releaseSlack();

  // Applies a permutation: new index k takes the particle at old index
  // new_to_old[k]. A permutation shorter than size() also deletes the particles
  // it leaves out. The stable ids travel with their particles.
  void permute(std::span<const std::int32_t> new_to_old);

  // Rewrites the inverse mass and inertia for a density (mass) scaling factor.
  void applyMassScale(double mass_scale);

  double* column(ParticleField f, int component = 0) { return real_[firstColumn(f) + component].data(); }
  const double* column(ParticleField f, int component = 0) const { return real_[firstColumn(f) + component].data(); }

  double* pos(int c) { return column(ParticleField::Position, c); }
  double* vel(int c) { return column(ParticleField::Velocity, c); }
  double* angVel(int c) { return column(ParticleField::AngularVelocity, c); }
  double* radius() { return column(ParticleField::Radius); }
  const double* pos(int c) const { return column(ParticleField::Position, c); }
  const double* vel(int c) const { return column(ParticleField::Velocity, c); }
  const double* angVel(int c) const { return column(ParticleField::AngularVelocity, c); }
  const double* radius() const { return column(ParticleField::Radius); }
  const double* mass() const { return column(ParticleField::Mass); }
  const double* invMass() const { return column(ParticleField::InvMass); }
  // Physical moment of inertia of sphere i, kg m^2 (derived, not stored).
  double momentOfInertia(std::size_t i) const { return sphereInertia(mass()[i], radius()[i]); }
  const double* invInertia() const { return column(ParticleField::InvInertia); }

  std::uint32_t* flags() { return flags_.data(); }
  const std::uint32_t* flags() const { return flags_.data(); }
  const std::int64_t* ids() const { return ids_.data(); }

  Eigen::Vector3d position(std::size_t i) const { return {pos(0)[i], pos(1)[i], pos(2)[i]}; }
  Eigen::Vector3d velocity(std::size_t i) const { return {vel(0)[i], vel(1)[i], vel(2)[i]}; }
  Eigen::Vector3d angularVelocity(std::size_t i) const { return {angVel(0)[i], angVel(1)[i], angVel(2)[i]}; }
  void setPosition(std::size_t i, const Eigen::Vector3d& x);
  void setVelocity(std::size_t i, const Eigen::Vector3d& v);
  void setAngularVelocity(std::size_t i, const Eigen::Vector3d& w);
  // Changes a radius and the mass and inertia that follow from it.
  void setRadius(std::size_t i, double radius, double density, double mass_scale);

  // Raw access for checkpoints: the columns of a field in schema order.
  std::vector<double>::size_type columnCount() const { return real_.size(); }
  AlignedVector<double>& rawColumn(std::size_t k) { return real_[k]; }
  AlignedVector<std::uint32_t>& rawFlags() { return flags_; }
  AlignedVector<std::int64_t>& rawIds() { return ids_; }
  // The id the next added particle receives: a checkpoint keeps it, since ids
  // of deleted particles are never issued again.
  std::int64_t nextId() const { return next_id_; }
  void setNextId(std::int64_t next) { next_id_ = next; }
  void resize(std::size_t n);

  static constexpr int firstColumn(ParticleField f) { return kFirstRealColumn[static_cast<int>(f)]; }

 private:
  std::vector<AlignedVector<double>> real_ = std::vector<AlignedVector<double>>(kRealColumnCount);
  AlignedVector<std::uint32_t> flags_;
  AlignedVector<std::int64_t> ids_;
  std::int64_t next_id_ = 0;
};

}  // namespace dem
