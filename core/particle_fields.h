// The particle schema: every per-particle field declared once, with its type,
// component count and SI unit. The store and checkpoints iterate this list
// instead of naming fields one by one. Forces are not
// fields: they live in the pair slots and wall contacts, and the step sums
// them per block (measurements.h gives a particle's net force).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace dem {

enum class ParticleField : std::uint8_t {
  Position,
  Velocity,
  AngularVelocity,
  Radius,
  Mass,        // physical mass, before density scaling
  InvMass,     // 1 / (scaled mass): what the integrator uses
  InvInertia,  // 1 / (scaled moment of inertia); the physical one is 2/5 m r^2
  Flags,
  Id,
};

enum class FieldType : std::uint8_t { Float64, UInt32, Int64 };

struct FieldSpec {
  ParticleField field;
  std::string_view name;
  FieldType type;
  int components;
  std::string_view unit;
};

inline constexpr std::array<FieldSpec, 9> kParticleFields{{
    {ParticleField::Position, "position", FieldType::Float64, 3, "m"},
    {ParticleField::Velocity, "velocity", FieldType::Float64, 3, "m/s"},
    {ParticleField::AngularVelocity, "angular_velocity", FieldType::Float64, 3, "rad/s"},
    {ParticleField::Radius, "radius", FieldType::Float64, 1, "m"},
    {ParticleField::Mass, "mass", FieldType::Float64, 1, "kg"},
    {ParticleField::InvMass, "inverse_scaled_mass", FieldType::Float64, 1, "1/kg"},
    {ParticleField::InvInertia, "inverse_scaled_inertia", FieldType::Float64, 1, "1/(kg m^2)"},
    {ParticleField::Flags, "flags", FieldType::UInt32, 1, "-"},
    {ParticleField::Id, "id", FieldType::Int64, 1, "-"},
}};

constexpr const FieldSpec& fieldSpec(ParticleField f) { return kParticleFields[static_cast<int>(f)]; }

// Bits of the Flags field.
namespace flag {
inline constexpr std::uint32_t kRotationLocked = 1u << 0;  // angular velocity held at zero
inline constexpr std::uint32_t kFixed = 1u << 1;           // neither translates nor rotates
}  // namespace flag

}  // namespace dem
