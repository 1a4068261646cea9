// From a case to the objects that run it: the system and its contact law,
// the apparatus' walls, the growth of the specimen, the time step and mass
// scaling, and the lab-test driver. Also the estimates `dem check` prints
// before anything runs.
#pragma once

#include <memory>

#include "apparatus.h"
#include "case_file.h"
#include "contact_law.h"
#include "lab_test.h"
#include "specimen.h"
#include "system.h"

namespace dem {

// The walls of whichever apparatus the case's test uses.
struct CaseApparatus {
  bool triaxial = false;
  TriaxialCell cell;  // triaxial
  NgiStack stack;     // simple shear
  Region specimenRegion(const System& system) const;
};

// The case's contact law with a given friction (growth and loading differ).
LinearSpringParams caseLaw(const Case& c, double friction);
// An empty system: the growth law, damping and skin of the case.
System makeCaseSystem(const Case& c);
CaseApparatus buildApparatus(const Case& c, System& system);
GrowthParams caseGrowth(const Case& c);

// After generation: the case's law, mass scaling and fixed time step. Throws
// TimeStepError when a fixed step is above the critical one.
struct TimeStepChoice {
  double time_step = 0.0;      // s
  double mass_scale = 1.0;     // -
  double critical_step = 0.0;  // s, of the scaled system at this moment
};
TimeStepChoice applyLoadingNumerics(const Case& c, System& system);

// The driver for the case's test on a generated, scaled system. Throws
// std::invalid_argument when the shear would not be quasi-static.
std::unique_ptr<LabTest> makeLabTest(const Case& c, System& system, const CaseApparatus& apparatus);

// Estimates before a run, from the case alone.
struct CaseEstimate {
  double particles = 0.0;        // expected count at generation
  double mass_scale = 1.0;       // -
  double critical_step = 0.0;    // s, of a smallest sphere with 10 contacts, scaled
  double shear_time_step = 0.0;  // s, numerics.shear_time_step or the preparation's
  double shear_mass_scale = 1.0; // -, the density scaling that step gives the shear
  double inertial_number = 0.0;  // of the shear at its peak strain rate
  double shear_steps = 0.0;      // steps of the shear or cyclic phase (cyclic: all cycles)
};
CaseEstimate estimateCase(const Case& c);

// Seeds of the case's random choices, derived from case.seed so that one
// number fixes the whole run.
std::uint64_t lockSeed(const Case& c);
std::uint64_t loosenSeed(const Case& c, int round);

}  // namespace dem
