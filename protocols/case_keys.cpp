#include "case_keys.h"

#include <sstream>

namespace dem {

namespace {

using enum KeyKind;
using D = Dimension;
constexpr double kBig = 1e300;

// The table. Keep it grouped by section, in the order a case file reads.
const KeySpec kKeys[] = {
    // --- [case]
    {"case.name", Text, D::Dimensionless, "", kAllTests, -kBig, kBig, false, false, "",
     "Name of the run; written into the results file."},
    {"case.test", Choice, D::Dimensionless, "", kAllTests, -kBig, kBig, false, false,
     "triaxial|static_simple_shear|cyclic_simple_shear", "Which lab test the case runs."},
    {"case.seed", Integer, D::Dimensionless, "1", kAllTests, 0, 9.0e15, false, false, "",
     "Seed of every random choice (placement, sizes, deletion, locked particles). Same seed, same run."},

    // --- [material]
    {"material.density", Quantity, D::Density, "2500 kg/m^3", kAllTests, 0, kBig, true, false, "",
     "Particle density (before any mass scaling)."},
    {"material.contact_modulus", Quantity, D::Stress, "2 GPa", kAllTests, 0, kBig, true, false, "",
     "Contact modulus Ec: a ball's normal stiffness is 4 Ec R, two balls in contact act in series (PFC3D 4)."},
    {"material.stiffness_ratio", Quantity, D::Dimensionless, "1", kAllTests, 0, kBig, true, false, "",
     "Normal to shear stiffness ratio kn/ks."},
    {"material.friction", Quantity, D::Dimensionless, "0.475", kAllTests, 0, 10, false, false, "",
     "Particle-particle Coulomb friction coefficient during shear or cycling."},
    {"material.local_damping", Quantity, D::Dimensionless, "0.7", kAllTests, 0, 1, false, false, "",
     "PFC-style local (non-viscous) damping coefficient, 0 <= alpha < 1."},
    {"material.radius_min", Quantity, D::Length, "0.125 mm", kAllTests, 0, kBig, true, false, "",
     "Smallest particle radius."},
    {"material.radius_max", Quantity, D::Length, "0.25 mm", kAllTests, 0, kBig, true, false, "",
     "Largest particle radius (at least radius_min)."},
    {"material.size_distribution", Choice, D::Dimensionless, "uniform_by_number", kAllTests, -kBig, kBig, false, false,
     "uniform_by_number|uniform_by_volume|grading",
     "How radii are drawn between radius_min and radius_max, or from the grading curve."},
    {"material.grading_diameters", QuantityList, D::Length, "[]", kAllTests, 0, kBig, true, false, "",
     "Grading curve: particle diameters, increasing (size_distribution = \"grading\")."},
    {"material.grading_passing", QuantityList, D::Fraction, "[]", kAllTests, 0, 1, false, false, "",
     "Grading curve: mass fraction passing each diameter, increasing to 100 %."},

    // --- [walls]
    {"walls.stiffness", Quantity, D::Stiffness, "auto", kAllTests, 0, kBig, true, true, "",
     "Normal stiffness of every wall (in series with the ball's 4 Ec R); auto: the mean ball stiffness 4 Ec R_mean."},
    {"walls.cap_friction", Quantity, D::Dimensionless, "0.475", kAllTests, 0, 10, false, false, "",
     "Friction of the platens (triaxial) or top and bottom caps (simple shear)."},
    {"walls.side_friction", Quantity, D::Dimensionless, "0", kAllTests, 0, 10, false, false, "",
     "Friction of the lateral wall (triaxial) or the rings (simple shear)."},

    // --- [apparatus]
    {"apparatus.diameter", Quantity, D::Length, "", kAllTests, 0, kBig, true, false, "",
     "Specimen diameter (inside of the lateral wall or rings)."},
    {"apparatus.height", Quantity, D::Length, "", kAllTests, 0, kBig, true, false, "",
     "Specimen height at generation (platen to platen, cap to cap)."},
    {"apparatus.rings", Integer, D::Dimensionless, "14", kSimpleShear, 1, 1000, false, false, "",
     "Number of stacked rings of the NGI device."},

    // --- [specimen]
    {"specimen.porosity", Quantity, D::Fraction, "", kAllTests, 0.2, 0.9, false, false, "",
     "Target porosity of the specimen at the consolidation stress."},
    {"specimen.porosity_region", Choice, D::Dimensionless, "container", kAllTests, -kBig, kBig, false, false,
     "container|interior",
     "Where the porosity is measured: the whole container, or its interior less one largest diameter along every "
     "wall (where PFC users place measurement spheres; walls loosen the packing next to them)."},
    {"specimen.porosity_tolerance", Quantity, D::Fraction, "0.002", kAllTests, 0, 0.1, true, false, "",
     "How close the consolidated porosity must come to the target."},
    {"specimen.porosity_control", Choice, D::Dimensionless, "deletion", kAllTests, -kBig, kBig, false, false,
     "deletion|none",
     "deletion: after consolidation delete random particles until the porosity reaches the target, then "
     "reconsolidate, as the study did; none: keep the porosity consolidation gives."},
    {"specimen.round_unbalanced_ratio", Quantity, D::Dimensionless, "1e-2", kAllTests, 0, 1, true, false, "",
     "Unbalanced-force ratio that ends a consolidation between deletion rounds, where only the porosity is "
     "measured (never stricter than consolidation.unbalanced_ratio); the last consolidation goes on to "
     "consolidation.unbalanced_ratio (before cycling, in the holds at fixed height)."},
    {"specimen.porosity_rounds", Integer, D::Dimensionless, "4", kAllTests, 1, 100, false, false, "",
     "Deletion and reconsolidation rounds allowed to meet the target."},
    {"specimen.generation_porosity", Quantity, D::Fraction, "auto", kAllTests, 0.2, 0.9, false, true, "",
     "Porosity the growth fills the apparatus to before consolidation; auto: the target porosity. Grow denser "
     "than the target when porosity_control is deletion."},
    {"specimen.growth_friction", Quantity, D::Dimensionless, "0", kAllTests, 0, 10, false, false, "",
     "Particle friction during generation. Keep it low: frictional spheres jam early and the growth then overloads "
     "them."},
    {"specimen.consolidation_friction", Quantity, D::Dimensionless, "auto", kAllTests, 0, 10, false, true, "",
     "Particle friction during the first consolidation (low: dense); auto: material.friction. Reconsolidation "
     "after deletion uses material.friction."},
    {"specimen.initial_size_fraction", Quantity, D::Fraction, "0.5", kAllTests, 0, 1, true, false, "",
     "Radii start at this share of their final size when placed."},
    {"specimen.growth_stages", Integer, D::Dimensionless, "40", kAllTests, 1, 1e6, false, false, "",
     "Radius increments of the generation."},
    {"specimen.steps_per_stage", Integer, D::Dimensionless, "100", kAllTests, 1, 1e9, false, false, "",
     "Relaxation steps after each increment."},
    {"specimen.max_settle_steps", Integer, D::Dimensionless, "40000", kAllTests, 0, 1e12, false, false, "",
     "Relaxation after the last increment, at most."},

    // --- [numerics]
    {"numerics.time_step", Quantity, D::Time, "2e-5 s", kAllTests, 0, kBig, true, true, "",
     "Time step of consolidation and shear; auto: time_step_safety x the critical step."},
    {"numerics.shear_time_step", Quantity, D::Time, "auto", kAllTests, 0, kBig, true, true, "",
     "Time step of the shear or cycling when it differs from the preparation's (with mass_scale auto the density "
     "scaling follows it, as step squared); auto: time_step. A smaller one lowers the inertial number and leaves "
     "the specimen, shared by cases that differ only in it, as it was."},
    {"numerics.mass_scale", Quantity, D::Dimensionless, "auto", kAllTests, 1, kBig, false, true, "",
     "Density scaling of inertia; auto: the smallest that makes time_step time_step_safety x critical."},
    {"numerics.time_step_safety", Quantity, D::Dimensionless, "0.5", kAllTests, 0, 1, true, false, "",
     "Share of the critical step used (growth always uses an automatic step)."},
    {"numerics.skin", Quantity, D::Length, "auto", kAllTests, 0, kBig, true, true, "",
     "Verlet skin of the neighbour lists; auto: 0.2 radius_min."},
    {"numerics.max_inertial_number", Quantity, D::Dimensionless, "1e-3", kAllTests, 0, 1, true, false, "",
     "Quasi-static bound: a case whose shear would exceed this inertial number is refused."},
    {"numerics.max_overlap", Quantity, D::Fraction, "0.1", kAllTests, 0, 1, true, false, "",
     "Blow-up guard: an overlap above this share of the smaller radius stops the run."},

    // --- [consolidation]
    {"consolidation.stress", Quantity, D::Stress, "", kAllTests, 0, kBig, true, false, "",
     "Consolidation stress: isotropic sigma_3 (triaxial) or vertical sigma_v (simple shear)."},
    {"consolidation.tolerance", Quantity, D::Fraction, "1 %", kAllTests, 0, 1, true, false, "",
     "Relative stress error accepted at equilibrium."},
    {"consolidation.unbalanced_ratio", Quantity, D::Dimensionless, "1e-3", kAllTests, 0, 1, true, false, "",
     "Unbalanced-force ratio accepted at equilibrium."},
    {"consolidation.hold_drift", Quantity, D::Dimensionless, "1e-4", kCyclicSimpleShear, 0, 1, true, false, "",
     "Before cycling the caps are held fixed until sigma_v stops relaxing: accepted change of its 1000-step mean, "
     "relative to the consolidation stress."},
    {"consolidation.hold_tolerance", Quantity, D::Fraction, "5 %", kCyclicSimpleShear, 0, 1, true, false, "",
     "A held sigma_v further than this from the consolidation stress is servoed back and held again (at once: it need "
     "not settle first)."},
    {"consolidation.hold_rounds", Integer, D::Dimensionless, "4", kCyclicSimpleShear, 1, 1000, false, false, "",
     "Holds at most before cycling; a last one that still relaxes out of the hold_tolerance band is an error."},
    {"consolidation.servo_relaxation", Quantity, D::Dimensionless, "0.5", kAllTests, 0, 1, true, false, "",
     "Servo gain: share of the stress error a wall corrects per step."},
    {"consolidation.max_steps", Integer, D::Dimensionless, "1000000", kAllTests, 1, 1e15, false, false, "",
     "A consolidation that has not converged after this many steps stops the run (may be raised on --resume)."},

    // --- [loading]
    {"loading.locked_fraction", Quantity, D::Fraction, "50 %", kAllTests, 0, 1, false, false, "",
     "Share of particles, picked at random, whose rotation is locked during shear, and for cycling from the "
     "holds at constant height before it (the caps fixed begin the loading phase)."},
    {"loading.record_every", Integer, D::Dimensionless, "500", kAllTests, 1, 1e12, false, false, "",
     "Steps between samples of the shear or cyclic time series."},

    // --- [triaxial]
    {"triaxial.axial_strain_rate", Quantity, D::StrainRate, "", kTriaxial, 0, kBig, true, false, "",
     "Axial strain rate of the platens, on the consolidated height."},
    {"triaxial.final_axial_strain", Quantity, D::Fraction, "20 %", kTriaxial, 0, 1, true, false, "",
     "Axial strain at which shear stops."},

    // --- [static_shear]
    {"static_shear.strain_rate", Quantity, D::StrainRate, "", kStaticSimpleShear, 0, kBig, true, false, "",
     "Shear strain rate of the rings."},
    {"static_shear.final_strain", Quantity, D::Fraction, "25 %", kStaticSimpleShear, 0, 10, true, false, "",
     "Shear strain at which shear stops."},

    // --- [cyclic]
    {"cyclic.strain_amplitude", Quantity, D::Fraction, "", kCyclicSimpleShear, 0, 1, true, false, "",
     "Amplitude of the sinusoidal shear strain."},
    {"cyclic.frequency", Quantity, D::Frequency, "2 Hz", kCyclicSimpleShear, 0, kBig, true, false, "",
     "Loading frequency."},
    {"cyclic.max_cycles", Integer, D::Dimensionless, "50", kCyclicSimpleShear, 1, 1e6, false, false, "",
     "Cycles after which the test stops."},
    {"cyclic.stop_ue", Quantity, D::Fraction, "95 %", kCyclicSimpleShear, 0, 1, true, false, "",
     "Pore pressure ratio ue at which the test stops."},
    {"cyclic.liquefaction_ue", Quantity, D::Fraction, "90 %", kCyclicSimpleShear, 0, 1, true, false, "",
     "ue whose first exceedance marks liquefaction (n_liq)."},

    // --- [output]
    {"output.snapshot_every", Integer, D::Dimensionless, "0", kAllTests, 0, 1e15, false, false, "",
     "Steps between particle snapshots during shear (0: snapshots at the end of each phase only)."},
    {"output.snapshot_contacts", Boolean, D::Dimensionless, "true", kAllTests, -kBig, kBig, false, false, "",
     "Include contact forces in the snapshots."},
    {"output.checkpoint_steps", Integer, D::Dimensionless, "200000", kAllTests, 0, 1e15, false, false, "",
     "Steps between checkpoints (0: by time only; may change on --resume)."},
    {"output.checkpoint_interval", Quantity, D::Time, "10 min", kAllTests, 0, kBig, true, false, "",
     "Wall-clock time between checkpoints; a killed run loses at most this much (may change on --resume)."},
    {"output.log_interval", Quantity, D::Time, "5 s", kAllTests, 0, kBig, true, false, "",
     "Wall-clock time between progress lines when the output is not a terminal (may change on --resume)."},
};

}  // namespace

std::span<const KeySpec> caseKeys() { return kKeys; }

bool isBookkeepingKey(std::string_view path) {
  return path == "consolidation.max_steps" || path == "output.checkpoint_steps" ||
         path == "output.checkpoint_interval" || path == "output.log_interval";
}

bool isShearOnlyKey(std::string_view path) {
  const std::string_view section = path.substr(0, path.find('.'));
  // The holds at constant height before cycling lock the rotations already.
  if (path == "loading.locked_fraction") return false;
  return section == "loading" || section == "triaxial" || section == "static_shear" || section == "cyclic" ||
         path == "case.name" || path == "numerics.max_inertial_number" || path == "numerics.shear_time_step" ||
         path == "output.snapshot_every";
}

const KeySpec* findKey(std::string_view path) {
  for (const KeySpec& k : kKeys)
    if (k.path == path) return &k;
  return nullptr;
}

unsigned testMaskOf(std::string_view test_name) {
  if (test_name == "triaxial") return kTriaxial;
  if (test_name == "static_simple_shear") return kStaticSimpleShear;
  if (test_name == "cyclic_simple_shear") return kCyclicSimpleShear;
  return 0;
}

std::string keysMarkdown() {
  std::ostringstream md;
  std::string_view section;
  auto testsText = [](unsigned mask) -> std::string {
    if (mask == kAllTests) return "all";
    std::string t;
    if (mask & kTriaxial) t += "triaxial ";
    if (mask & kStaticSimpleShear) t += "static ";
    if (mask & kCyclicSimpleShear) t += "cyclic ";
    if (!t.empty()) t.pop_back();
    return t;
  };
  for (const KeySpec& k : kKeys) {
    const std::string_view s = k.path.substr(0, k.path.find('.'));
    if (s != section) {
      section = s;
      md << "\n### [" << s << "]\n\n| key | unit | default | tests | meaning |\n| --- | --- | --- | --- | --- |\n";
    }
    std::string unit;
    if (k.kind == Quantity || k.kind == QuantityList) unit = acceptedUnits(k.dimension);
    if (k.kind == Integer) unit = "integer";
    if (k.kind == Boolean) unit = "true / false";
    if (k.kind == Choice) {
      unit = "one of: ";
      for (char c : k.choices) unit += c == '|' ? std::string(", ") : std::string(1, c);
    }
    if (k.kind == Text) unit = "text";
    md << "| `" << k.path.substr(k.path.find('.') + 1) << "` | " << unit << " | ";
    if (k.default_text.empty()) {
      md << "**required**";
    } else {
      md << '`' << k.default_text << '`';
    }
    md << " | " << testsText(k.tests) << " | " << k.meaning << " |\n";
  }
  return md.str();
}

}  // namespace dem
