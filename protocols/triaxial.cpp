#include "triaxial.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "loading_rate.h"
#include "measurements.h"
#include "specimen.h"
#include "state_stream.h"

namespace dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TriaxialTest::TriaxialTest(System& system, TriaxialCell cell, TriaxialParams params)
    : system_(system), cell_(cell), params_(params) {
  if (!(params_.confining_stress > 0.0)) throw std::invalid_argument("confining stress must be positive (Pa)");
  if (!(params_.axial_strain_rate > 0.0)) throw std::invalid_argument("axial strain rate must be positive (1/s)");
  if (!(params_.locked_fraction >= 0.0 && params_.locked_fraction <= 1.0))
    throw std::invalid_argument("locked fraction must lie in [0, 1]");
  servo_.target_stress = params_.confining_stress;
  servo_.relaxation = params_.servo_relaxation;
  if (params_.record_every == 0) throw std::invalid_argument("record_every must be at least 1 step");
  // Refuse a loading that is not quasi-static before any work is done.
  const double inertial = inertialNumber();
  if (inertial > params_.max_inertial_number) {
    std::ostringstream msg;
    msg << "triaxial shear is not quasi-static: inertial number " << inertial << " exceeds the bound "
        << params_.max_inertial_number << "; lower the axial strain rate (now " << params_.axial_strain_rate
        << " 1/s) to at most " << params_.axial_strain_rate * params_.max_inertial_number / inertial
        << " 1/s, or raise the mass scaling";
    throw std::invalid_argument(msg.str());
  }
}

double TriaxialTest::axialStress() const {
  const auto& w = system_.walls();
  const double r = w[cell_.lateral].radius;
  return 0.5 * (w[cell_.top].normal_force + w[cell_.bottom].normal_force) / (kPi * r * r);
}

double TriaxialTest::lateralStress() const {
  const auto& w = system_.walls();
  return w[cell_.lateral].normal_force / (2.0 * kPi * w[cell_.lateral].radius * cell_.specimenHeight(system_));
}

double TriaxialTest::inertialNumber() const {
  return dem::inertialNumber(system_, params_.axial_strain_rate, params_.confining_stress);
}

void TriaxialTest::driveLateralServo() {
  Wall& lateral = system_.walls()[cell_.lateral];
  const double area = 2.0 * kPi * lateral.radius * cell_.specimenHeight(system_);
  lateral.radial_velocity = -servo_.inwardSpeed(lateralStress(), area, lateral.contact_stiffness_sum,
                                                system_.timeStep(), servoFallbackStiffness(lateral));
}

void TriaxialTest::driveAxialServo() {
  Wall& top = system_.walls()[cell_.top];
  const double r = system_.walls()[cell_.lateral].radius;
  top.velocity.z() = -servo_.inwardSpeed(axialStress(), kPi * r * r, top.contact_stiffness_sum, system_.timeStep(),
                                         servoFallbackStiffness(top));
}

// --- Whole phases.

std::uint64_t TriaxialTest::consolidate() {
  beginConsolidation();
  while (!advanceConsolidation(UINT64_MAX)) {
  }
  return state_.steps;
}

std::vector<TriaxialSample> TriaxialTest::shear() {
  beginShear();
  while (!advanceShear(UINT64_MAX)) {
  }
  return samples_;
}

// --- Consolidation.

void TriaxialTest::beginConsolidation(bool /*strict: the triaxial servo holds the stress through shear*/) {
  state_ = TriaxialState{};
  state_.servo_max_speed = servoSpeedLimit(system_);
}

bool TriaxialTest::advanceConsolidation(std::uint64_t max_steps) {
  servo_.max_speed = state_.servo_max_speed;
  const double target = params_.confining_stress;
  for (std::uint64_t n = 0; n < max_steps; ++n) {
    if (state_.steps >= params_.max_consolidation_steps) {
      std::ostringstream msg;
      msg << "triaxial consolidation did not reach " << target << " Pa within " << state_.steps << " steps (axial "
          << axialStress() << " Pa, lateral " << lateralStress() << " Pa, unbalanced-force ratio "
          << unbalancedForceRatio(system_)
          << "); raise consolidation.max_steps or loosen consolidation.unbalanced_ratio";
      throw std::runtime_error(msg.str());
    }
    system_.step();
    ++state_.steps;
    driveAxialServo();
    driveLateralServo();
    if (state_.steps % 200 == 0 && std::abs(axialStress() - target) < params_.consolidation_tolerance * target &&
        std::abs(lateralStress() - target) < params_.consolidation_tolerance * target &&
        unbalancedForceRatio(system_) < params_.consolidation_unbalanced) {
      system_.walls()[cell_.top].velocity.setZero();
      state_.height0 = cell_.specimenHeight(system_);
      const double r = system_.walls()[cell_.lateral].radius;
      state_.volume0 = kPi * r * r * state_.height0;
      return true;
    }
  }
  return false;
}

// --- Shear.

TriaxialSample TriaxialTest::sample() const {
  TriaxialSample s;
  const double h = cell_.specimenHeight(system_);
  const double r = system_.walls()[cell_.lateral].radius;
  s.time = system_.time() - state_.shear_start_time;
  s.axial_strain = state_.height0 > 0.0 ? (state_.height0 - h) / state_.height0 : 0.0;
  s.volumetric_strain = state_.volume0 > 0.0 ? (state_.volume0 - kPi * r * r * h) / state_.volume0 : 0.0;
  s.sigma_axial = axialStress();
  s.sigma_lateral = lateralStress();
  s.deviator = s.sigma_axial - s.sigma_lateral;
  s.friction_angle_deg = std::asin(std::clamp(s.deviator / (s.sigma_axial + s.sigma_lateral), -1.0, 1.0)) * 180.0 / kPi;
  s.porosity = porosity(system_, cell_.specimenRegion(system_));
  s.coordination = coordination(system_).mechanical;
  return s;
}

void TriaxialTest::beginShear() {
  if (state_.height0 <= 0.0)
    throw std::logic_error("triaxial shear needs a consolidated specimen: call consolidate() first");
  const TriaxialState consolidated = state_;
  state_ = TriaxialState{};
  state_.height0 = consolidated.height0;
  state_.volume0 = consolidated.volume0;
  lockRandomRotations(system_, params_.locked_fraction, params_.lock_seed);
  state_.servo_max_speed = servoSpeedLimit(system_);
  state_.shear_start_time = system_.time();
  system_.walls()[cell_.top].velocity = Eigen::Vector3d(0, 0, -params_.axial_strain_rate * state_.height0);
  samples_.assign(1, sample());
}

bool TriaxialTest::advanceShear(std::uint64_t max_steps) {
  servo_.max_speed = state_.servo_max_speed;
  for (std::uint64_t n = 0; n < max_steps && !state_.finished; ++n) {
    system_.step();
    driveLateralServo();
    if (++state_.steps % params_.record_every == 0) {
      samples_.push_back(sample());
      state_.finished = samples_.back().axial_strain >= params_.final_axial_strain;
    }
  }
  if (state_.finished) system_.walls()[cell_.top].velocity.setZero();
  return state_.finished;
}

double TriaxialTest::shearProgress() const {
  const double strain = params_.axial_strain_rate * static_cast<double>(state_.steps) * system_.timeStep();
  return std::min(1.0, strain / params_.final_axial_strain);
}

KeyQuantity TriaxialTest::keyQuantity() const {
  const double h = cell_.specimenHeight(system_);
  const double strain = state_.height0 > 0.0 ? (state_.height0 - h) / state_.height0 : 0.0;
  return {"axial strain", 100.0 * strain, "%"};
}

// --- Results.

std::vector<Column> TriaxialTest::shearTable() const {
  std::vector<Column> t{{"time", "s", {}},
                              {"axial_strain", "-", {}},
                              {"volumetric_strain", "-", {}},
                              {"sigma_axial", "Pa", {}},
                              {"sigma_lateral", "Pa", {}},
                              {"deviator_stress", "Pa", {}},
                              {"friction_angle", "deg", {}},
                              {"porosity", "-", {}},
                              {"coordination", "-", {}}};
  for (const TriaxialSample& s : samples_) {
    const double row[] = {s.time,     s.axial_strain,       s.volumetric_strain, s.sigma_axial, s.sigma_lateral,
                          s.deviator, s.friction_angle_deg, s.porosity,          s.coordination};
    for (std::size_t c = 0; c < t.size(); ++c) t[c].values.push_back(row[c]);
  }
  return t;
}

std::vector<LabTest::Metric> TriaxialTest::metrics() const {
  const TriaxialSample* peak = &samples_.front();
  for (const TriaxialSample& s : samples_)
    if (s.deviator > peak->deviator) peak = &s;
  const TriaxialSample& last = samples_.back();
  return {{"peak_deviator_stress", peak->deviator, "Pa"},
          {"axial_strain_at_peak", peak->axial_strain, "-"},
          {"peak_friction_angle", peak->friction_angle_deg, "deg"},
          {"final_deviator_stress", last.deviator, "Pa"},
          {"final_volumetric_strain", last.volumetric_strain, "-"},
          {"final_friction_angle", last.friction_angle_deg, "deg"}};
}

void TriaxialTest::saveState(StateWriter& out) const {
  out.write("triaxial.state", state_);
  out.writeVector("triaxial.samples", samples_);
}

void TriaxialTest::loadState(StateReader& in) {
  state_ = in.read<decltype(state_)>("triaxial.state");
  in.readVector("triaxial.samples", samples_);
}

}  // namespace dem
