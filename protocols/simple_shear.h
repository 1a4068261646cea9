// Simple shear in an NGI stack: K0 consolidation under a servo on the top
// wall, then either monotonic shear at constant vertical stress (static, SDSS)
// or strain-controlled cyclic shear at constant volume (CDSS).
//
// Shear moves every ring sideways by the shear strain times its mid-height,
// and the top wall by the strain times the specimen height; the bottom wall
// stays. In a dry constant-volume test the drop of vertical stress stands for
// the excess pore pressure of an undrained one (Finn et al. 1978; Dyvik et al.
// 1987): ue = (sigma_v0 - sigma_v) / sigma_v0.
#pragma once

#include <cstdint>
#include <vector>

#include "apparatus.h"
#include "lab_test.h"
#include "servo.h"
#include "system.h"

namespace dem {

struct SimpleShearParams {
  double vertical_stress = 100e3;         // Pa, consolidation (and SDSS) vertical stress
  double servo_relaxation = 0.5;          // -
  double consolidation_tolerance = 0.01;  // relative, -
  double consolidation_unbalanced = 1e-3;  // unbalanced-force ratio accepted, -
  // Before constant-volume cycling the specimen must be at rest with its caps
  // fixed: with stiff contacts (overlaps of about 1e-5 of a diameter at
  // 100 kPa) a creep of 1e-5 in height relaxes sigma_v by more than half. A
  // strict consolidation therefore ends in holds at constant height, each
  // until sigma_v stops relaxing, with the servo in between while the held
  // stress is off the target by more than hold_tolerance.
  double hold_unbalanced = 1e-3;  // unbalanced-force ratio accepted at the end of a hold, -
  double hold_drift = 1e-4;      // change of the 1000-step mean of sigma_v accepted, relative to the target, -
  double hold_tolerance = 0.05;  // held sigma_v accepted, relative to the target, -
  int hold_rounds = 4;           // holds at most; a last one still off the target is an error
  std::uint64_t max_consolidation_steps = 1000000;
  double max_inertial_number = 1e-3;  // quasi-static bound, -
  std::uint64_t record_every = 200;   // steps between samples
  double locked_fraction = 0.0;       // share of particles whose rotation is locked in shear, -
  std::uint64_t lock_seed = 1;
  // Static shear.
  double shear_strain_rate = 0.1;    // 1/s
  double final_shear_strain = 0.25;  // -
  // Cyclic shear.
  double cyclic_strain_amplitude = 0.003;  // -
  double frequency = 2.0;                  // Hz
  int max_cycles = 50;
  double stop_pore_pressure_ratio = 0.95;  // -
  double liquefaction_ratio = 0.90;        // -
};

struct SimpleShearSample {
  double time = 0.0;                  // s, since the start of shear
  double shear_strain = 0.0;          // -
  double shear_stress = 0.0;          // Pa, from the caps' horizontal forces
  double vertical_stress = 0.0;       // Pa
  double vertical_stress_mean = 0.0;  // Pa, static shear: mean over the steps since the previous sample
  double vertical_strain = 0.0;       // -, compression positive
  double pore_pressure_ratio = 0.0;   // -, cyclic only
};

struct CyclicResult {
  std::vector<SimpleShearSample> samples;
  std::vector<double> peak_ue_per_cycle;  // peak ue in each completed cycle, -
  int cycles_to_liquefaction = 0;         // first cycle with peak ue > liquefaction ratio; 0: none
};

enum class SimpleShearMode { Static, Cyclic };

// The driver's memory between steps (saved in checkpoints as it is).
struct SimpleShearState {
  std::uint64_t steps = 0;  // steps in the present phase
  double height0 = 0.0;     // m, specimen height at the end of consolidation
  double stress_sum = 0.0;        // consolidation hold, static shear: vertical stress summed since the last check, Pa
  double stress_window_mean = 0.0;  // consolidation hold: mean vertical stress of the last 1000 steps, Pa
  double shear_start_time = 0.0;  // s
  double strain = 0.0;            // static: shear strain reached, -
  double sigma_v0 = 0.0;          // cyclic: vertical stress at the start of cycling, Pa
  double peak_in_cycle = 0.0;     // cyclic: highest ue in the present cycle, -
  double servo_max_speed = 0.0;   // m/s
  double cycle_time_step = 0.0;   // cyclic: the step the sine is counted in (fixed at the start), s
  std::uint64_t steps_per_cycle = 0;
  int cycles_to_liquefaction = 0;
  std::int32_t hold_round = 0;  // consolidation: holds finished so far
  std::uint8_t strict = 1;      // consolidation: end in holds at constant height
  std::uint8_t holding = 0;     // consolidation: the caps are fixed, the servo off
  std::uint8_t finished = 0;  // a byte, not a bool: read back from checkpoints
};

class SimpleShearTest : public LabTest {
 public:
  // Throws std::invalid_argument when the shear would not be quasi-static.
  SimpleShearTest(System& system, NgiStack stack, SimpleShearParams params,
                  SimpleShearMode mode = SimpleShearMode::Static);

  // Whole phases at once (tests and scripts).
  std::uint64_t consolidate();
  std::vector<SimpleShearSample> shearStatic();
  CyclicResult shearCyclic();

  // The phases in chunks (the case runner).
  void beginConsolidation(bool strict = true) override;
  bool advanceConsolidation(std::uint64_t max_steps) override;
  void setEquilibriumRatio(double unbalanced_ratio) override { params_.consolidation_unbalanced = unbalanced_ratio; }
  void beginShear() override;
  bool advanceShear(std::uint64_t max_steps) override;
  double shearProgress() const override;
  KeyQuantity keyQuantity() const override;
  Region specimenRegion() const override { return stack_.specimenRegion(system_); }
  double consolidationStress() const override { return params_.vertical_stress; }
  double shearInertialNumber() const override;
  double controlledStress() const override { return verticalStress(); }
  std::vector<Column> shearTable() const override;
  std::vector<Metric> metrics() const override;
  std::vector<Column> cycleTable() const override;
  void saveState(StateWriter& out) const override;
  void loadState(StateReader& in) override;

  double inertialNumber(double peak_strain_rate) const;
  double verticalStress() const;
  double shearStress() const;
  const std::vector<SimpleShearSample>& samples() const { return samples_; }
  const std::vector<double>& peakUePerCycle() const { return peak_ue_per_cycle_; }

 private:
  void setShearRate(double strain_rate);
  SimpleShearSample sample(double shear_strain) const;
  void driveServo();
  bool stepStatic();
  bool stepCyclic();
  void closeCycle();
  std::uint64_t stepsPerCycle() const;

  System& system_;
  NgiStack stack_;
  SimpleShearParams params_;
  SimpleShearMode mode_;
  StressServo servo_;
  SimpleShearState state_;
  std::vector<SimpleShearSample> samples_;
  std::vector<double> peak_ue_per_cycle_;
};

}  // namespace dem
