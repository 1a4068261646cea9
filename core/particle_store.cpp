#include "particle_store.h"

#include <stdexcept>

namespace dem {

void ParticleStore::resize(std::size_t n) {
  for (auto& c : real_) c.resize(n, 0.0);
  flags_.resize(n, 0);
  ids_.resize(n, 0);
}

std::size_t ParticleStore::add(const NewParticle& p, double mass_scale) {
  if (!(p.radius > 0.0)) throw std::invalid_argument("particle radius must be positive");
  if (!(p.density > 0.0)) throw std::invalid_argument("particle density must be positive");
  const std::size_t i = size();
  resize(i + 1);
  ids_[i] = next_id_++;
  flags_[i] = p.flags;
  setPosition(i, p.position);
  setVelocity(i, p.velocity);
  setRadius(i, p.radius, p.density, mass_scale);
  return i;
}

void ParticleStore::setPosition(std::size_t i, const Eigen::Vector3d& x) {
  for (int c = 0; c < 3; ++c) pos(c)[i] = x[c];
}
void ParticleStore::setVelocity(std::size_t i, const Eigen::Vector3d& v) {
  for (int c = 0; c < 3; ++c) vel(c)[i] = v[c];
}
void ParticleStore::setAngularVelocity(std::size_t i, const Eigen::Vector3d& w) {
  for (int c = 0; c < 3; ++c) angVel(c)[i] = w[c];
}

void ParticleStore::setRadius(std::size_t i, double r, double density, double mass_scale) {
  const double m = sphereMass(r, density);
  const double inertia = sphereInertia(m, r);
  column(ParticleField::Radius)[i] = r;
  column(ParticleField::Mass)[i] = m;
  column(ParticleField::InvMass)[i] = 1.0 / (m * mass_scale);
  column(ParticleField::InvInertia)[i] = 1.0 / (inertia * mass_scale);
}

void ParticleStore::applyMassScale(double mass_scale) {
  const std::size_t n = size();
  const double* m = mass();
  double* inv_m = column(ParticleField::InvMass);
  double* inv_i = column(ParticleField::InvInertia);
  for (std::size_t i = 0; i < n; ++i) {
    inv_m[i] = 1.0 / (m[i] * mass_scale);
    inv_i[i] = 1.0 / (momentOfInertia(i) * mass_scale);
  }
}

namespace {
template <class Vec>
void shrinkIfSlack(Vec& column) {
  if (column.capacity() > column.size() + column.size() / 16) column.shrink_to_fit();
}
}  // namespace

void ParticleStore::releaseSlack() {
  for (auto& c : real_) shrinkIfSlack(c);
  shrinkIfSlack(flags_);
  shrinkIfSlack(ids_);
}

namespace {
template <class Vec>
void gatherInto(Vec& column, std::span<const std::int32_t> new_to_old, Vec& scratch) {
  const std::size_t n = new_to_old.size();
  scratch.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) scratch[k] = column[static_cast<std::size_t>(new_to_old[k])];
  column.swap(scratch);
}
}  // namespace

void ParticleStore::permute(std::span<const std::int32_t> new_to_old) {
  AlignedVector<double> scratch;
  for (auto& c : real_) gatherInto(c, new_to_old, scratch);
  AlignedVector<std::uint32_t> flag_scratch;
  gatherInto(flags_, new_to_old, flag_scratch);
  AlignedVector<std::int64_t> id_scratch;
  gatherInto(ids_, new_to_old, id_scratch);
}

}  // namespace dem
