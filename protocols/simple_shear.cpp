#include "simple_shear.h"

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

SimpleShearTest::SimpleShearTest(System& system, NgiStack stack, SimpleShearParams params, SimpleShearMode mode)
    : system_(system), stack_(std::move(stack)), params_(params), mode_(mode) {
  if (!(params_.vertical_stress > 0.0)) throw std::invalid_argument("vertical stress must be positive (Pa)");
  if (params_.record_every == 0) throw std::invalid_argument("record_every must be at least 1 step");
  servo_.target_stress = params_.vertical_stress;
  servo_.relaxation = params_.servo_relaxation;
  const double static_rate = params_.shear_strain_rate;
  const double cyclic_rate = params_.cyclic_strain_amplitude * 2.0 * kPi * params_.frequency;
  const double inertial = inertialNumber(std::max(static_rate, cyclic_rate));
  if (inertial > params_.max_inertial_number) {
    std::ostringstream msg;
    msg << "simple shear is not quasi-static: inertial number " << inertial << " exceeds the bound "
        << params_.max_inertial_number << " at the peak shear strain rate " << std::max(static_rate, cyclic_rate)
        << " 1/s; slow the shear or raise the mass scaling";
    throw std::invalid_argument(msg.str());
  }
}

double SimpleShearTest::inertialNumber(double peak_strain_rate) const {
  return dem::inertialNumber(system_, peak_strain_rate, params_.vertical_stress);
}

double SimpleShearTest::shearInertialNumber() const {
  return inertialNumber(mode_ == SimpleShearMode::Static
                            ? params_.shear_strain_rate
                            : params_.cyclic_strain_amplitude * 2.0 * kPi * params_.frequency);
}

double SimpleShearTest::verticalStress() const {
  const auto& w = system_.walls();
  return 0.5 * (w[stack_.top].normal_force + w[stack_.bottom].normal_force) / (kPi * stack_.radius * stack_.radius);
}

double SimpleShearTest::shearStress() const {
  // The particles drag the top cap back (-x) and the bottom cap forward (+x).
  const auto& w = system_.walls();
  return 0.5 * (w[stack_.bottom].force.x() - w[stack_.top].force.x()) / (kPi * stack_.radius * stack_.radius);
}

void SimpleShearTest::driveServo() {
  Wall& top = system_.walls()[stack_.top];
  const double area = kPi * stack_.radius * stack_.radius;
  top.velocity.z() = -servo_.inwardSpeed(verticalStress(), area, top.contact_stiffness_sum, system_.timeStep(),
                                         servoFallbackStiffness(top));
}

// --- Whole phases.

std::uint64_t SimpleShearTest::consolidate() {
  beginConsolidation();
  while (!advanceConsolidation(UINT64_MAX)) {
  }
  return state_.steps;
}

std::vector<SimpleShearSample> SimpleShearTest::shearStatic() {
  mode_ = SimpleShearMode::Static;
  beginShear();
  while (!advanceShear(UINT64_MAX)) {
  }
  return samples_;
}

CyclicResult SimpleShearTest::shearCyclic() {
  mode_ = SimpleShearMode::Cyclic;
  beginShear();
  while (!advanceShear(UINT64_MAX)) {
  }
  return {samples_, peak_ue_per_cycle_, state_.cycles_to_liquefaction};
}

// --- Consolidation.

void SimpleShearTest::beginConsolidation(bool strict) {
  state_ = SimpleShearState{};
  state_.strict = strict ? 1 : 0;
  state_.servo_max_speed = servoSpeedLimit(system_);
}

bool SimpleShearTest::advanceConsolidation(std::uint64_t max_steps) {
  servo_.max_speed = state_.servo_max_speed;
  const double target = params_.vertical_stress;
  constexpr std::uint64_t kCheckEvery = 1000;
  for (std::uint64_t n = 0; n < max_steps; ++n) {
    if (state_.steps >= params_.max_consolidation_steps) {
      std::ostringstream msg;
      msg << "simple shear consolidation did not reach " << target << " Pa within " << state_.steps
          << " steps (vertical " << verticalStress() << " Pa, unbalanced-force ratio " << unbalancedForceRatio(system_)
          << (state_.holding ? ", holding the height" : "")
          << "); raise consolidation.max_steps or loosen consolidation.unbalanced_ratio";
      throw std::runtime_error(msg.str());
    }
    system_.step();
    ++state_.steps;
    if (!state_.holding) {
      driveServo();
      if (state_.steps % kCheckEvery != 0) continue;
      if (std::abs(verticalStress() - target) >= params_.consolidation_tolerance * target ||
          unbalancedForceRatio(system_) >= params_.consolidation_unbalanced)
        continue;
      system_.walls()[stack_.top].velocity.setZero();
      if (!state_.strict) {
        state_.height0 = stack_.specimenHeight(system_);
        return true;
      }
      // The caps fixed for constant volume begin the loading phase: the
      // study's share of rotations is locked from here (without it a loose
      // specimen rolls on and its held stress falls away).
      lockRandomRotations(system_, params_.locked_fraction, params_.lock_seed);
      state_.holding = 1;
      state_.stress_sum = 0.0;
      state_.stress_window_mean = 0.0;
      continue;
    }
    // Holding: the caps stay where the servo left them until the stress,
    // averaged over a window (vibrations make single values noisy), stops relaxing.
    state_.stress_sum += verticalStress();
    if (state_.steps % kCheckEvery != 0) continue;
    const double mean = state_.stress_sum / static_cast<double>(kCheckEvery);
    const bool first_window = state_.stress_window_mean == 0.0;
    const bool settled = !first_window && std::abs(mean - state_.stress_window_mean) < params_.hold_drift * target &&
                         unbalancedForceRatio(system_) < params_.hold_unbalanced;
    // Relaxed out of the band already: waiting for it to settle gains nothing,
    // except in the last hold, whose settled stress decides.
    const bool off = std::abs(mean - target) >= params_.hold_tolerance * target;
    const bool last = state_.hold_round + 1 >= params_.hold_rounds;
    state_.stress_sum = 0.0;
    state_.stress_window_mean = mean;
    if (!settled && (!off || last)) continue;
    ++state_.hold_round;
    if (!off) {
      state_.height0 = stack_.specimenHeight(system_);
      return true;
    }
    if (state_.hold_round >= params_.hold_rounds) {
      std::ostringstream msg;
      msg << "the consolidated specimen does not hold its vertical stress at constant height: after "
          << state_.hold_round << " holds it came to rest at " << mean << " Pa, more than " << params_.hold_tolerance
          << " of the target " << target
          << " Pa away; raise consolidation.hold_rounds or consolidation.hold_tolerance, or lower "
             "consolidation.unbalanced_ratio so the servo leaves it closer to rest";
      throw std::runtime_error(msg.str());
    }
    state_.holding = 0;  // relaxed too far from the target: servo again, then hold again
    unlockRotations(system_);
  }
  return false;
}

// --- Shear.

void SimpleShearTest::setShearRate(double strain_rate) {
  auto& w = system_.walls();
  const double ring_height = stack_.height / static_cast<double>(stack_.rings.size());
  for (std::size_t k = 0; k < stack_.rings.size(); ++k)
    w[stack_.rings[k]].velocity.x() = strain_rate * (static_cast<double>(k) + 0.5) * ring_height;
  w[stack_.top].velocity.x() = strain_rate * stack_.specimenHeight(system_);
}

SimpleShearSample SimpleShearTest::sample(double shear_strain) const {
  SimpleShearSample s;
  s.time = system_.time() - state_.shear_start_time;
  s.shear_strain = shear_strain;
  s.shear_stress = shearStress();
  s.vertical_stress = verticalStress();
  s.vertical_strain = state_.height0 > 0.0 ? (state_.height0 - stack_.specimenHeight(system_)) / state_.height0 : 0.0;
  return s;
}

std::uint64_t SimpleShearTest::stepsPerCycle() const { return state_.steps_per_cycle; }

void SimpleShearTest::beginShear() {
  if (state_.height0 <= 0.0)
    throw std::logic_error("simple shear needs a consolidated specimen: call consolidate() first");
  const double height0 = state_.height0;
  const std::int32_t holds = state_.hold_round;
  state_ = SimpleShearState{};
  state_.height0 = height0;
  state_.hold_round = holds;
  samples_.clear();
  peak_ue_per_cycle_.clear();
  lockRandomRotations(system_, params_.locked_fraction, params_.lock_seed);
  state_.shear_start_time = system_.time();
  state_.servo_max_speed = servoSpeedLimit(system_);
  if (mode_ == SimpleShearMode::Static) {
    samples_.push_back(sample(0.0));
    samples_.back().vertical_stress_mean = samples_.back().vertical_stress;
  } else {
    // Constant volume: caps fixed vertically from here on.
    system_.walls()[stack_.top].velocity.setZero();
    system_.computeForces();
    state_.sigma_v0 = verticalStress();
    // The drive counts time in steps of the step at the start; an automatic
    // step that changes later does not stretch the cycles.
    state_.cycle_time_step = system_.timeStep();
    state_.steps_per_cycle =
        static_cast<std::uint64_t>(std::llround(1.0 / (params_.frequency * state_.cycle_time_step)));
    samples_.push_back(sample(0.0));
  }
}

bool SimpleShearTest::advanceShear(std::uint64_t max_steps) {
  servo_.max_speed = state_.servo_max_speed;
  for (std::uint64_t n = 0; n < max_steps && !state_.finished; ++n)
    state_.finished = mode_ == SimpleShearMode::Static ? stepStatic() : stepCyclic();
  if (state_.finished) {
    setShearRate(0.0);
    system_.walls()[stack_.top].velocity.setZero();
  }
  return state_.finished;
}

bool SimpleShearTest::stepStatic() {
  setShearRate(params_.shear_strain_rate);
  system_.step();
  state_.strain += params_.shear_strain_rate * system_.timeStep();
  // The servo keeps the vertical stress while the specimen dilates or contracts.
  driveServo();
  state_.stress_sum += verticalStress();
  if (++state_.steps % params_.record_every == 0) {
    samples_.push_back(sample(state_.strain));
    samples_.back().vertical_stress_mean = state_.stress_sum / static_cast<double>(params_.record_every);
    state_.stress_sum = 0.0;
  }
  return state_.strain >= params_.final_shear_strain;
}

void SimpleShearTest::closeCycle() {
  peak_ue_per_cycle_.push_back(state_.peak_in_cycle);
  if (state_.cycles_to_liquefaction == 0 && state_.peak_in_cycle > params_.liquefaction_ratio)
    state_.cycles_to_liquefaction = static_cast<int>(peak_ue_per_cycle_.size());
  state_.peak_in_cycle = 0.0;
}

bool SimpleShearTest::stepCyclic() {
  const double omega = 2.0 * kPi * params_.frequency;
  const double dt = state_.cycle_time_step;
  const auto step = static_cast<double>(state_.steps);
  // Velocity at the middle of the step, so the displacement follows the sine exactly.
  setShearRate(params_.cyclic_strain_amplitude * omega * std::cos(omega * (step + 0.5) * dt));
  system_.step();
  ++state_.steps;
  const double strain = params_.cyclic_strain_amplitude * std::sin(omega * (step + 1.0) * dt);
  const double ue = (state_.sigma_v0 - verticalStress()) / state_.sigma_v0;
  state_.peak_in_cycle = std::max(state_.peak_in_cycle, ue);
  if (state_.steps % params_.record_every == 0) {
    SimpleShearSample s = sample(strain);
    s.pore_pressure_ratio = ue;
    samples_.push_back(s);
  }
  const bool cycle_done = state_.steps % stepsPerCycle() == 0;
  if (cycle_done) closeCycle();
  if (ue >= params_.stop_pore_pressure_ratio) {
    // Stopped inside a cycle: that cycle counts, with the peak it reached.
    if (!cycle_done) closeCycle();
    return true;
  }
  return static_cast<int>(peak_ue_per_cycle_.size()) >= params_.max_cycles;
}

double SimpleShearTest::shearProgress() const {
  if (mode_ == SimpleShearMode::Static) return std::min(1.0, state_.strain / params_.final_shear_strain);
  const double cycles =
      static_cast<double>(state_.steps) / static_cast<double>(std::max<std::uint64_t>(1, stepsPerCycle()));
  return std::min(1.0, cycles / params_.max_cycles);
}

KeyQuantity SimpleShearTest::keyQuantity() const {
  if (mode_ == SimpleShearMode::Static) return {"shear strain", 100.0 * state_.strain, "%"};
  const double ue = state_.sigma_v0 > 0.0 ? (state_.sigma_v0 - verticalStress()) / state_.sigma_v0 : 0.0;
  return {"ue", 100.0 * ue, "%"};
}

// --- Results.

std::vector<Column> SimpleShearTest::shearTable() const {
  std::vector<Column> t{{"time", "s", {}},
                              {"shear_strain", "-", {}},
                              {"shear_stress", "Pa", {}},
                              {"vertical_stress", "Pa", {}},
                              {"vertical_strain", "-", {}}};
  if (mode_ == SimpleShearMode::Static) t.push_back({"vertical_stress_mean", "Pa", {}});
  if (mode_ == SimpleShearMode::Cyclic) t.push_back({"pore_pressure_ratio", "-", {}});
  for (const SimpleShearSample& s : samples_) {
    t[0].values.push_back(s.time);
    t[1].values.push_back(s.shear_strain);
    t[2].values.push_back(s.shear_stress);
    t[3].values.push_back(s.vertical_stress);
    t[4].values.push_back(s.vertical_strain);
    t[5].values.push_back(mode_ == SimpleShearMode::Static ? s.vertical_stress_mean : s.pore_pressure_ratio);
  }
  return t;
}

std::vector<Column> SimpleShearTest::cycleTable() const {
  if (mode_ != SimpleShearMode::Cyclic) return {};
  std::vector<Column> t{{"cycle", "-", {}}, {"peak_pore_pressure_ratio", "-", {}}};
  for (std::size_t k = 0; k < peak_ue_per_cycle_.size(); ++k) {
    t[0].values.push_back(static_cast<double>(k + 1));
    t[1].values.push_back(peak_ue_per_cycle_[k]);
  }
  return t;
}

std::vector<LabTest::Metric> SimpleShearTest::metrics() const {
  std::vector<Metric> m;
  if (mode_ == SimpleShearMode::Static) {
    double peak = 0.0;
    for (const SimpleShearSample& s : samples_) peak = std::max(peak, s.shear_stress);
    const SimpleShearSample& last = samples_.back();
    m.push_back({"peak_shear_stress", peak, "Pa"});
    m.push_back({"final_shear_stress", last.shear_stress, "Pa"});
    m.push_back({"final_stress_ratio", last.shear_stress / params_.vertical_stress, "-"});
    m.push_back({"final_vertical_strain", last.vertical_strain, "-"});
    // How well the servo held sigma_v: the worst mean over a sampling interval.
    double worst = 0.0;
    for (std::size_t k = 1; k < samples_.size(); ++k)
      worst = std::max(worst, std::abs(samples_[k].vertical_stress_mean - params_.vertical_stress));
    m.push_back({"sigma_v_max_error", worst / params_.vertical_stress, "-"});
    return m;
  }
  auto ueAfter = [&](std::size_t cycle) {
    // A run stopped at ue = 95 % keeps that value for the cycles it did not run.
    if (peak_ue_per_cycle_.empty()) return 0.0;
    return cycle <= peak_ue_per_cycle_.size() ? peak_ue_per_cycle_[cycle - 1] : peak_ue_per_cycle_.back();
  };
  m.push_back({"sigma_v0", state_.sigma_v0, "Pa"});
  m.push_back({"consolidation_holds", static_cast<double>(state_.hold_round), "-"});
  m.push_back({"ue_1", ueAfter(1), "-"});
  m.push_back({"ue_final", ueAfter(peak_ue_per_cycle_.size()), "-"});
  if (params_.max_cycles >= 50) m.push_back({"ue_50", ueAfter(50), "-"});
  m.push_back({"cycles_run", static_cast<double>(peak_ue_per_cycle_.size()), "-"});
  m.push_back({"cycles_to_liquefaction", static_cast<double>(state_.cycles_to_liquefaction), "-"});
  return m;
}

void SimpleShearTest::saveState(StateWriter& out) const {
  out.write("simple_shear.state", state_);
  out.writeVector("simple_shear.samples", samples_);
  out.writeVector("simple_shear.peak_ue", peak_ue_per_cycle_);
}

void SimpleShearTest::loadState(StateReader& in) {
  state_ = in.read<decltype(state_)>("simple_shear.state");
  in.readVector("simple_shear.samples", samples_);
  in.readVector("simple_shear.peak_ue", peak_ue_per_cycle_);
}

}  // namespace dem
