#include "particle_store.h"

#include <limits>
#include <stdexcept>
#include <string>

namespace dem {

ParticleStore::Place ParticleStore::place(ParticleField f, int component) {
  const std::size_t c = static_cast<std::size_t>(component);
  switch (f) {
    case ParticleField::Position:
      return {&position_, c, kRecordWidth};
    case ParticleField::Velocity:
      return {&velocity_, c, kRecordWidth};
    case ParticleField::AngularVelocity:
      return {&spin_, c, kRecordWidth};
    case ParticleField::Radius:
      return {&position_, 3, kRecordWidth};
    case ParticleField::InvMass:
      return {&velocity_, 3, kRecordWidth};
    case ParticleField::InvInertia:
      return {&spin_, 3, kRecordWidth};
    case ParticleField::Mass:
      return {&mass_, 0, 1};
    default:
      break;
  }
  throw std::logic_error("particle field '" + std::string(fieldSpec(f).name) + "' is not real-valued");
}

std::vector<double> ParticleStore::copyColumn(ParticleField f, int component) const {
  const Place at = const_cast<ParticleStore*>(this)->place(f, component);
  std::vector<double> out(size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = (*at.array)[at.offset + at.stride * i];
  return out;
}

void ParticleStore::assignColumn(ParticleField f, int component, std::span<const double> values) {
  if (values.size() != size())
    throw std::invalid_argument("particle column '" + std::string(fieldSpec(f).name) + "' has " +
                                std::to_string(values.size()) + " values for " + std::to_string(size()) + " particles");
  const Place at = place(f, component);
  for (std::size_t i = 0; i < values.size(); ++i) (*at.array)[at.offset + at.stride * i] = values[i];
}

const AlignedVector<double>& ParticleStore::rawArray(std::size_t k) const {
  const AlignedVector<double>* arrays[kArrayCount] = {&position_, &velocity_, &spin_, &mass_};
  if (k >= kArrayCount) throw std::out_of_range("particle array " + std::to_string(k) + " does not exist");
  return *arrays[k];
}

void ParticleStore::resize(std::size_t n) {
  for (auto* records : {&position_, &velocity_, &spin_}) records->resize(kRecordWidth * n, 0.0);
  mass_.resize(n, 0.0);
  flags_.resize(n, 0);
  ids_.resize(n, 0);
}

std::size_t ParticleStore::add(const NewParticle& p, double mass_scale) {
  if (!(p.radius > 0.0)) throw std::invalid_argument("particle radius must be positive");
  if (!(p.density > 0.0)) throw std::invalid_argument("particle density must be positive");
  if (next_id_ > std::numeric_limits<std::int32_t>::max())
    throw std::length_error("a system holds particle ids below 2^31, and " + std::to_string(next_id_) +
                            " particles have been created in this one");
  const std::size_t i = size();
  resize(i + 1);
  ids_[i] = static_cast<std::int32_t>(next_id_++);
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
  position_[kRecordWidth * i + 3] = r;
  mass_[i] = m;
  velocity_[kRecordWidth * i + 3] = 1.0 / (m * mass_scale);
  spin_[kRecordWidth * i + 3] = 1.0 / (inertia * mass_scale);
}

void ParticleStore::applyMassScale(double mass_scale) {
  const std::size_t n = size();
  for (std::size_t i = 0; i < n; ++i) {
    velocity_[kRecordWidth * i + 3] = 1.0 / (mass_[i] * mass_scale);
    spin_[kRecordWidth * i + 3] = 1.0 / (momentOfInertia(i) * mass_scale);
  }
}

void ParticleStore::scaleMotion(double factor) {
  const std::size_t n = size();
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      velocity_[kRecordWidth * i + static_cast<std::size_t>(c)] *= factor;
      spin_[kRecordWidth * i + static_cast<std::size_t>(c)] *= factor;
    }
}

namespace {
template <class Vec>
void shrinkIfSlack(Vec& column) {
  if (column.capacity() > column.size() + column.size() / 16) column.shrink_to_fit();
}
}  // namespace

void ParticleStore::releaseSlack() {
  for (auto* a : {&position_, &velocity_, &spin_, &mass_}) shrinkIfSlack(*a);
  shrinkIfSlack(flags_);
  shrinkIfSlack(ids_);
}

namespace {
// Element k of the result is element new_to_old[k] of `column`, an element
// being `width` consecutive values.
template <class Vec>
void gatherInto(Vec& column, std::span<const std::int32_t> new_to_old, Vec& scratch, std::size_t width = 1) {
  const std::size_t n = new_to_old.size();
  scratch.resize(width * n);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t c = 0; c < width; ++c)
      scratch[width * k + c] = column[width * static_cast<std::size_t>(new_to_old[k]) + c];
  column.swap(scratch);
}
}  // namespace

void ParticleStore::permute(std::span<const std::int32_t> new_to_old) {
  AlignedVector<double> scratch;
  for (auto* records : {&position_, &velocity_, &spin_}) gatherInto(*records, new_to_old, scratch, kRecordWidth);
  gatherInto(mass_, new_to_old, scratch);
  AlignedVector<std::uint32_t> flag_scratch;
  gatherInto(flags_, new_to_old, flag_scratch);
  AlignedVector<std::int32_t> id_scratch;
  gatherInto(ids_, new_to_old, id_scratch);
}

}  // namespace dem
