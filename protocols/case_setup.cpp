#include "case_setup.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "simple_shear.h"
#include "triaxial.h"

namespace dem {

namespace {

constexpr double kPi = 3.14159265358979323846;

SizeDistribution caseSizes(const Case& c) {
  const std::string& kind = c.text("material.size_distribution");
  const double r_min = c.number("material.radius_min"), r_max = c.number("material.radius_max");
  if (kind == "uniform_by_volume") return SizeDistribution::uniformByVolume(r_min, r_max);
  if (kind == "grading")
    return SizeDistribution::grading(c.list("material.grading_diameters"), c.list("material.grading_passing"));
  return SizeDistribution::uniformByNumber(r_min, r_max);
}

double meanRadius(const Case& c) {
  if (c.text("material.size_distribution") == "grading") {
    const auto& d = c.list("material.grading_diameters");
    return 0.25 * (d.front() + d.back());
  }
  return 0.5 * (c.number("material.radius_min") + c.number("material.radius_max"));
}

double wallStiffness(const Case& c) {
  // The study does not give it; the mean ball stiffness 4 Ec R is the common choice.
  if (c.isAuto("walls.stiffness")) return 4.0 * c.number("material.contact_modulus") * meanRadius(c);
  return c.number("walls.stiffness");
}

double peakShearRate(const Case& c) {
  switch (c.test()) {
    case kTriaxial:
      return c.number("triaxial.axial_strain_rate");
    case kStaticSimpleShear:
      return c.number("static_shear.strain_rate");
    default:
      return c.number("cyclic.strain_amplitude") * 2.0 * kPi * c.number("cyclic.frequency");
  }
}

// Mass scale that makes `dt` a `safety` share of a critical step `critical_unscaled`.
double massScaleFor(double dt, double safety, double critical_unscaled) {
  const double ratio = dt / (safety * critical_unscaled);
  return std::max(1.0, ratio * ratio);
}

}  // namespace

Region CaseApparatus::specimenRegion(const System& system) const {
  return triaxial ? cell.specimenRegion(system) : stack.specimenRegion(system);
}

LinearSpringParams caseLaw(const Case& c, double friction) {
  LinearSpringParams p;
  p.stiffness_mode = LinearSpringParams::StiffnessMode::Modulus;
  p.modulus = c.number("material.contact_modulus");
  p.normal_to_shear_ratio = c.number("material.stiffness_ratio");
  p.friction = friction;
  return p;
}

System makeCaseSystem(const Case& c) {
  SystemParams sp;
  sp.skin = c.isAuto("numerics.skin") ? 0.2 * c.number("material.radius_min") : c.number("numerics.skin");
  sp.local_damping = c.number("material.local_damping");
  return System(linearSpringLaw(caseLaw(c, c.number("specimen.growth_friction"))), sp);
}

CaseApparatus buildApparatus(const Case& c, System& system) {
  CaseApparatus a;
  const double k = wallStiffness(c);
  const WallMaterial caps{k, c.number("walls.cap_friction")};
  const WallMaterial sides{k, c.number("walls.side_friction")};
  const double radius = 0.5 * c.number("apparatus.diameter"), height = c.number("apparatus.height");
  a.triaxial = c.test() == kTriaxial;
  if (a.triaxial)
    a.cell = TriaxialCell::build(system, radius, height, caps, sides);
  else
    a.stack = NgiStack::build(system, radius, height, static_cast<int>(c.integer("apparatus.rings")), caps, sides);
  return a;
}

GrowthParams caseGrowth(const Case& c) {
  GrowthParams g;
  g.sizes = caseSizes(c);
  g.density = c.number("material.density");
  g.target_porosity = c.isAuto("specimen.generation_porosity") ? c.number("specimen.porosity")
                                                               : c.number("specimen.generation_porosity");
  g.initial_size_fraction = c.number("specimen.initial_size_fraction");
  g.growth_stages = static_cast<int>(c.integer("specimen.growth_stages"));
  g.steps_per_stage = static_cast<int>(c.integer("specimen.steps_per_stage"));
  g.max_settle_steps = static_cast<int>(c.integer("specimen.max_settle_steps"));
  g.time_step_safety = c.number("numerics.time_step_safety");
  g.seed = static_cast<std::uint64_t>(c.integer("case.seed"));
  return g;
}

TimeStepChoice applyLoadingNumerics(const Case& c, System& system) {
  // The consolidation friction sets the density, as PFC users control it; the
  // material's friction comes in for shear at the latest.
  const double friction = c.isAuto("specimen.consolidation_friction") ? c.number("material.friction")
                                                                      : c.number("specimen.consolidation_friction");
  system.setLaw(linearSpringLaw(caseLaw(c, friction)));
  const double safety = c.number("numerics.time_step_safety");
  // The critical step with the masses as they are, at scale 1.
  system.setMassScale(1.0);
  const double critical_unscaled = system.criticalTimeStep();
  TimeStepChoice choice;
  if (c.isAuto("numerics.time_step")) {
    choice.mass_scale = c.isAuto("numerics.mass_scale") ? 1.0 : c.number("numerics.mass_scale");
    choice.time_step = safety * critical_unscaled * std::sqrt(choice.mass_scale);
  } else {
    choice.time_step = c.number("numerics.time_step");
    choice.mass_scale = c.isAuto("numerics.mass_scale") ? massScaleFor(choice.time_step, safety, critical_unscaled)
                                                        : c.number("numerics.mass_scale");
  }
  system.setMassScale(choice.mass_scale);
  // One fixed step from here on: the cyclic drive counts cycles in steps.
  system.setTimeStep(choice.time_step);
  choice.critical_step = system.criticalTimeStep();
  return choice;
}

std::uint64_t lockSeed(const Case& c) { return static_cast<std::uint64_t>(c.integer("case.seed")) * 7919u + 11u; }
std::uint64_t loosenSeed(const Case& c, int round) {
  return static_cast<std::uint64_t>(c.integer("case.seed")) * 104729u + 17u + static_cast<std::uint64_t>(round);
}

namespace {
// The drivers refuse a shear that is not quasi-static when they are made,
// with the density scaling of the moment. The runner changes the step, and
// with mass_scale auto the scaling, at the start of shear
// (numerics.shear_time_step), which moves the inertial number by the ratio of
// the steps: their bound moves with it. The runner checks the case's bound
// itself once the shear's step is in place.
double earlyInertialBound(const Case& c, const System& system) {
  const double bound = c.number("numerics.max_inertial_number");
  if (c.isAuto("numerics.shear_time_step") || !c.isAuto("numerics.mass_scale")) return bound;
  return bound * system.timeStep() / c.number("numerics.shear_time_step");
}
}  // namespace

std::unique_ptr<LabTest> makeLabTest(const Case& c, System& system, const CaseApparatus& apparatus) {
  const double stress = c.number("consolidation.stress");
  if (apparatus.triaxial) {
    TriaxialParams t;
    t.confining_stress = stress;
    t.axial_strain_rate = c.number("triaxial.axial_strain_rate");
    t.final_axial_strain = c.number("triaxial.final_axial_strain");
    t.locked_fraction = c.number("loading.locked_fraction");
    t.lock_seed = lockSeed(c);
    t.max_inertial_number = earlyInertialBound(c, system);
    t.servo_relaxation = c.number("consolidation.servo_relaxation");
    t.consolidation_tolerance = c.number("consolidation.tolerance");
    t.consolidation_unbalanced = c.number("consolidation.unbalanced_ratio");
    t.max_consolidation_steps = static_cast<std::uint64_t>(c.integer("consolidation.max_steps"));
    t.record_every = static_cast<std::uint64_t>(c.integer("loading.record_every"));
    return std::make_unique<TriaxialTest>(system, apparatus.cell, t);
  }
  SimpleShearParams p;
  p.vertical_stress = stress;
  p.servo_relaxation = c.number("consolidation.servo_relaxation");
  p.consolidation_tolerance = c.number("consolidation.tolerance");
  p.consolidation_unbalanced = c.number("consolidation.unbalanced_ratio");
  if (c.test() == kCyclicSimpleShear) {
    p.hold_unbalanced = c.number("consolidation.unbalanced_ratio");
    p.hold_drift = c.number("consolidation.hold_drift");
    p.hold_tolerance = c.number("consolidation.hold_tolerance");
    p.hold_rounds = static_cast<int>(c.integer("consolidation.hold_rounds"));
  }
  p.max_consolidation_steps = static_cast<std::uint64_t>(c.integer("consolidation.max_steps"));
  p.max_inertial_number = earlyInertialBound(c, system);
  p.record_every = static_cast<std::uint64_t>(c.integer("loading.record_every"));
  p.locked_fraction = c.number("loading.locked_fraction");
  p.lock_seed = lockSeed(c);
  SimpleShearMode mode = SimpleShearMode::Static;
  if (c.test() == kStaticSimpleShear) {
    p.shear_strain_rate = c.number("static_shear.strain_rate");
    p.final_shear_strain = c.number("static_shear.final_strain");
    p.cyclic_strain_amplitude = 0.0;
  } else {
    mode = SimpleShearMode::Cyclic;
    p.shear_strain_rate = 0.0;
    p.cyclic_strain_amplitude = c.number("cyclic.strain_amplitude");
    p.frequency = c.number("cyclic.frequency");
    p.max_cycles = static_cast<int>(c.integer("cyclic.max_cycles"));
    p.stop_pore_pressure_ratio = c.number("cyclic.stop_ue");
    p.liquefaction_ratio = c.number("cyclic.liquefaction_ue");
  }
  return std::make_unique<SimpleShearTest>(system, apparatus.stack, p, mode);
}

CaseEstimate estimateCase(const Case& c) {
  CaseEstimate e;
  const double radius = 0.5 * c.number("apparatus.diameter"), height = c.number("apparatus.height");
  const double r_mean = meanRadius(c), r_min = c.number("material.radius_min");
  const double r_max = c.number("material.radius_max");
  // Mean sphere volume of a uniform-by-number distribution: E[r^3] = (b^4 - a^4) / (4 (b - a)).
  const double mean_cube =
      r_max > r_min ? (std::pow(r_max, 4) - std::pow(r_min, 4)) / (4.0 * (r_max - r_min)) : r_min * r_min * r_min;
  const double grown = c.isAuto("specimen.generation_porosity") ? c.number("specimen.porosity")
                                                                : c.number("specimen.generation_porosity");
  e.particles = (1.0 - grown) * kPi * radius * radius * height / (4.0 / 3.0 * kPi * mean_cube);
  // Smallest sphere against 10 equal ones, k = 10 x (4 Ec r / 2) (two balls in
  // series): dense specimens' stiffest particles come close to that.
  const double k = 10.0 * 2.0 * c.number("material.contact_modulus") * r_min;
  const double mass = c.number("material.density") * 4.0 / 3.0 * kPi * r_min * r_min * r_min;
  const double critical_unscaled = std::sqrt(mass / k);
  const double safety = c.number("numerics.time_step_safety");
  double dt = 0.0;
  if (c.isAuto("numerics.time_step")) {
    e.mass_scale = c.isAuto("numerics.mass_scale") ? 1.0 : c.number("numerics.mass_scale");
    dt = safety * critical_unscaled * std::sqrt(e.mass_scale);
  } else {
    dt = c.number("numerics.time_step");
    e.mass_scale =
        c.isAuto("numerics.mass_scale") ? massScaleFor(dt, safety, critical_unscaled) : c.number("numerics.mass_scale");
  }
  e.critical_step = critical_unscaled * std::sqrt(e.mass_scale);
  // The runner's change of step at the start of shear, if the case asks for one.
  e.shear_time_step = dt;
  e.shear_mass_scale = e.mass_scale;
  if (!c.isAuto("numerics.shear_time_step")) {
    e.shear_time_step = c.number("numerics.shear_time_step");
    const double ratio = e.shear_time_step / dt;
    if (c.isAuto("numerics.mass_scale")) e.shear_mass_scale = std::max(1.0, e.mass_scale * ratio * ratio);
    dt = e.shear_time_step;
  }
  const double rate = peakShearRate(c);
  e.inertial_number = rate * 2.0 * r_mean *
                      std::sqrt(c.number("material.density") * e.shear_mass_scale / c.number("consolidation.stress"));
  switch (c.test()) {
    case kTriaxial:
      e.shear_steps = c.number("triaxial.final_axial_strain") / rate / dt;
      break;
    case kStaticSimpleShear:
      e.shear_steps = c.number("static_shear.final_strain") / rate / dt;
      break;
    default:
      e.shear_steps = static_cast<double>(c.integer("cyclic.max_cycles")) / c.number("cyclic.frequency") / dt;
  }
  return e;
}

}  // namespace dem
