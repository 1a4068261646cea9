// Specimen generation by radius expansion (the PFC users' way): spheres are
// placed without overlap at a fraction of their size inside the apparatus,
// then grown in stages and relaxed, so that the solid volume, and so the
// porosity of the container, is the target one.
//
// The friction of the system's contact law during growth is the caller's
// choice (low friction makes dense specimens, high friction loose ones): set
// the law before calling and the test's law afterwards.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "region.h"
#include "size_distribution.h"
#include "system.h"

namespace dem {

struct GrowthParams {
  SizeDistribution sizes = SizeDistribution::uniformByNumber(1.25e-4, 2.5e-4);
  double density = 2500.0;                // kg/m^3
  double target_porosity = 0.42;          // of the container, -
  double initial_size_fraction = 0.5;     // radii start at this share of their final value, -
  int growth_stages = 40;                 // radius increments
  int steps_per_stage = 100;              // relaxation steps after each increment
  int max_settle_steps = 40000;           // relaxation after the last increment, at most
  double settle_unbalanced_ratio = 1e-3;  // stop relaxing below this unbalanced-force ratio, -
  double time_step_safety = 0.3;          // automatic step = safety x critical step, -
  std::uint64_t seed = 1;
};

struct SpecimenReport {
  std::size_t particles = 0;
  double porosity = 0.0;                             // of the container, -
  double mechanical_coordination = 0.0;              // rattlers excluded, -
  Eigen::Matrix3d fabric = Eigen::Matrix3d::Zero();  // -
  double mean_stress = 0.0;                          // Pa, Love-Weber, compression positive
  double unbalanced_ratio = 0.0;                     // -
  std::uint64_t steps = 0;                           // steps the generation took
};

// Fills an empty system inside `container` (whose walls the caller has added).
// The same seed gives the same specimen on any thread count.
SpecimenReport growSpecimen(System& system, const Region& container, const GrowthParams& params);

// Locks the rotation of a random share of the particles (chosen by id, so
// the same seed picks the same particles whatever the storage order), the
// study's stand-in for the interlocking of angular grains. Returns how many.
std::size_t lockRandomRotations(System& system, double fraction, std::uint64_t seed);
// Every particle free to rotate again.
void unlockRotations(System& system);

// Measures the specimen now (porosity, coordination, fabric, stress).
SpecimenReport describeSpecimen(System& system, const Region& container);

// Deletes particles at random (seeded) until the container's porosity reaches
// the target from below, the way the study loosened its loose specimen.
// Returns how many were deleted.
std::size_t loosenByDeletion(System& system, const Region& container, double target_porosity, std::uint64_t seed);

}  // namespace dem
