// Structure-of-arrays particle storage. The fields the pair kernel reads
// together are packed into three arrays of 4-double records (lane.h): position
// and radius, velocity and inverse scaled mass, angular velocity and inverse
// scaled inertia. The physical mass is a plain column. Every array is 64-byte
// aligned. The schema (particle_fields.h) and the checkpoints see columns, one
// per field component, whatever the layout.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "aligned_vector.h"
#include "lane.h"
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
  // Multiplies every velocity and spin by `factor`.
  void scaleMotion(double factor);

  // Component `component` of a real-valued field, i.e. one column of the schema.
  std::vector<double> copyColumn(ParticleField f, int component = 0) const;
  void assignColumn(ParticleField f, int component, std::span<const double> values);

  // Column c of the records (a view of nothing while the store is empty:
  // the records then hold no element c to point at).
  Lane<double> pos(int c) { return column(position_, c); }
  Lane<double> vel(int c) { return column(velocity_, c); }
  Lane<double> angVel(int c) { return column(spin_, c); }
  Lane<const double> pos(int c) const { return column(position_, c); }
  Lane<const double> vel(int c) const { return column(velocity_, c); }
  Lane<const double> angVel(int c) const { return column(spin_, c); }
  Lane<const double> radius() const { return column(position_, 3); }
  Lane<const double> invMass() const { return column(velocity_, 3); }
  Lane<const double> invInertia() const { return column(spin_, 3); }
  const double* mass() const { return mass_.data(); }
  // Physical moment of inertia of sphere i, kg m^2 (derived, not stored).
  double momentOfInertia(std::size_t i) const { return sphereInertia(mass()[i], radius()[i]); }

  // The records themselves, kRecordWidth doubles a particle: (x, y, z, r) in
  // m, (vx, vy, vz, 1/m) in m/s and 1/kg, (wx, wy, wz, 1/I) in rad/s and 1/(kg m^2).
  double* positionRecords() { return position_.data(); }
  double* velocityRecords() { return velocity_.data(); }
  double* spinRecords() { return spin_.data(); }
  const double* positionRecords() const { return position_.data(); }
  const double* velocityRecords() const { return velocity_.data(); }
  const double* spinRecords() const { return spin_.data(); }

  std::uint32_t* flags() { return flags_.data(); }
  const std::uint32_t* flags() const { return flags_.data(); }
  const std::int32_t* ids() const { return ids_.data(); }

  Eigen::Vector3d position(std::size_t i) const { return {pos(0)[i], pos(1)[i], pos(2)[i]}; }
  Eigen::Vector3d velocity(std::size_t i) const { return {vel(0)[i], vel(1)[i], vel(2)[i]}; }
  Eigen::Vector3d angularVelocity(std::size_t i) const { return {angVel(0)[i], angVel(1)[i], angVel(2)[i]}; }
  void setPosition(std::size_t i, const Eigen::Vector3d& x);
  void setVelocity(std::size_t i, const Eigen::Vector3d& v);
  void setAngularVelocity(std::size_t i, const Eigen::Vector3d& w);
  // Changes a radius and the mass and inertia that follow from it.
  void setRadius(std::size_t i, double radius, double density, double mass_scale);

  // Raw access for checkpoints and byte-wise comparisons: the four real
  // arrays (the three record arrays, then mass), flags and ids.
  static constexpr std::size_t kArrayCount = 4;
  const AlignedVector<double>& rawArray(std::size_t k) const;
  AlignedVector<std::uint32_t>& rawFlags() { return flags_; }
  AlignedVector<std::int32_t>& rawIds() { return ids_; }
  const AlignedVector<std::uint32_t>& rawFlags() const { return flags_; }
  const AlignedVector<std::int32_t>& rawIds() const { return ids_; }
  // The id the next added particle receives: a checkpoint keeps it, since ids
  // of deleted particles are never issued again.
  std::int64_t nextId() const { return next_id_; }
  void setNextId(std::int64_t next) { next_id_ = next; }
  void resize(std::size_t n);

 private:
  // Where component c of field f lives: its array, and the offset and
  // stride of element i in it (offset + stride i).
  struct Place {
    AlignedVector<double>* array;
    std::size_t offset, stride;
  };
  Place place(ParticleField f, int component);

  AlignedVector<double> position_, velocity_, spin_;  // kRecordWidth doubles a particle
  static Lane<double> column(AlignedVector<double>& records, int c) {
    return Lane<double>(records.empty() ? nullptr : records.data() + c);
  }
  static Lane<const double> column(const AlignedVector<double>& records, int c) {
    return Lane<const double>(records.empty() ? nullptr : records.data() + c);
  }
  AlignedVector<double> mass_;
  AlignedVector<std::uint32_t> flags_;
  // Ids are held in 32 bits (4 bytes a particle less; add() refuses the 2^31st
  // particle of a system), and written to files in 64.
  AlignedVector<std::int32_t> ids_;
  std::int64_t next_id_ = 0;
};

}  // namespace dem
