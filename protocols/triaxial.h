// Drained triaxial compression in a TriaxialCell: isotropic consolidation
// under stress servos, then axial compression at a constant axial strain rate
// with the lateral servo holding the confining stress, and the rotation of a
// chosen share of the particles locked during shear only (as in the study).
#pragma once

#include <cstdint>
#include <vector>

#include "apparatus.h"
#include "lab_test.h"
#include "servo.h"
#include "system.h"

namespace dem {

struct TriaxialParams {
  double confining_stress = 100e3;   // Pa, sigma_3
  double axial_strain_rate = 0.1;    // 1/s, engineering, on the consolidated height
  double final_axial_strain = 0.15;  // -
  double locked_fraction = 0.0;      // share of particles whose rotation is locked in shear, -
  std::uint64_t lock_seed = 1;
  double max_inertial_number = 1e-3;       // quasi-static bound, -
  double servo_relaxation = 0.2;           // servo gain, fraction of the stress error per step, -
  double consolidation_tolerance = 0.01;   // relative stress error accepted, -
  double consolidation_unbalanced = 1e-3;  // unbalanced-force ratio accepted, -
  std::uint64_t max_consolidation_steps = 200000;
  std::uint64_t record_every = 500;  // steps between samples in shear
};

// One sample of the test, compression positive.
struct TriaxialSample {
  double time = 0.0;                // s
  double axial_strain = 0.0;        // -
  double volumetric_strain = 0.0;   // -, compression positive
  double sigma_axial = 0.0;         // Pa, mean of the two platens
  double sigma_lateral = 0.0;       // Pa
  double deviator = 0.0;            // Pa, sigma_axial - sigma_lateral
  double friction_angle_deg = 0.0;  // mobilised, asin((s1 - s3) / (s1 + s3))
  double porosity = 0.0;            // -
  double coordination = 0.0;        // mechanical, -
};

// The driver's memory between steps (saved in checkpoints as it is).
struct TriaxialState {
  std::uint64_t steps = 0;        // steps in the present phase
  double height0 = 0.0;           // m, at the end of consolidation
  double volume0 = 0.0;           // m^3
  double shear_start_time = 0.0;  // s
  double servo_max_speed = 0.0;   // m/s
  std::uint8_t finished = 0;      // a byte, not a bool: read back from checkpoints
};

class TriaxialTest : public LabTest {
 public:
  // Throws std::invalid_argument when the loading would not be quasi-static
  // (inertial number above the bound).
  TriaxialTest(System& system, TriaxialCell cell, TriaxialParams params);

  // Whole phases at once: consolidation returns the steps it took (throws if
  // it does not converge); shear returns the samples, the first at zero strain.
  std::uint64_t consolidate();
  std::vector<TriaxialSample> shear();

  // The phases in chunks (the case runner).
  void beginConsolidation(bool strict = true) override;
  bool advanceConsolidation(std::uint64_t max_steps) override;
  void setEquilibriumRatio(double unbalanced_ratio) override { params_.consolidation_unbalanced = unbalanced_ratio; }
  void beginShear() override;
  bool advanceShear(std::uint64_t max_steps) override;
  double shearProgress() const override;
  KeyQuantity keyQuantity() const override;
  Region specimenRegion() const override { return cell_.specimenRegion(system_); }
  double consolidationStress() const override { return params_.confining_stress; }
  double shearInertialNumber() const override { return inertialNumber(); }
  double controlledStress() const override { return axialStress(); }
  std::vector<Column> shearTable() const override;
  std::vector<Metric> metrics() const override;
  void saveState(StateWriter& out) const override;
  void loadState(StateReader& in) override;

  // I = strain rate x mean diameter x sqrt(scaled density / confining stress).
  double inertialNumber() const;
  TriaxialSample sample() const;
  double axialStress() const;
  double lateralStress() const;
  const std::vector<TriaxialSample>& samples() const { return samples_; }

 private:
  void driveLateralServo();
  void driveAxialServo();

  System& system_;
  TriaxialCell cell_;
  TriaxialParams params_;
  StressServo servo_;
  TriaxialState state_;
  std::vector<TriaxialSample> samples_;
};

}  // namespace dem
