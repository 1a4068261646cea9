// What the case runner needs of a lab-test driver: two long phases
// (consolidation, then shear or cycling) that advance in chunks of steps, so
// the runner can report progress, take checkpoints and write snapshots
// between chunks without changing a single bit of the trajectory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "region.h"
#include "results_file.h"
#include "system.h"

namespace dem {

class StateWriter;
class StateReader;

// The phase's headline number for a progress line ("ue 0.41", "strain 3.2 %").
struct KeyQuantity {
  std::string name;
  double value = 0.0;
  std::string unit;
};

class LabTest {
 public:
  virtual ~LabTest() = default;

  // Consolidation to the case's stress; advance() returns true once in
  // equilibrium. A strict one also ends at rest with the loading walls fixed
  // (the state shear starts from); a preliminary one, between deletions, does not.
  virtual void beginConsolidation(bool strict = true) = 0;
  virtual bool advanceConsolidation(std::uint64_t max_steps) = 0;
  // The unbalanced-force ratio that counts as equilibrium from now on (the
  // runner relaxes it between deletion rounds). Not part of the saved state:
  // the runner sets it again after loading a checkpoint.
  virtual void setEquilibriumRatio(double unbalanced_ratio) = 0;
  // Shear (or cycling): begin() locks rotations and records the first sample.
  virtual void beginShear() = 0;
  virtual bool advanceShear(std::uint64_t max_steps) = 0;

  // Share of the shear phase done, 0..1, and its key quantity now.
  virtual double shearProgress() const = 0;
  virtual KeyQuantity keyQuantity() const = 0;
  // The specimen's present extent (for porosity).
  virtual Region specimenRegion() const = 0;
  // The inertial number of the shear at its peak strain rate with the masses
  // as they are now.
  virtual double shearInertialNumber() const = 0;
  // The consolidation stress the test holds, Pa.
  virtual double consolidationStress() const = 0;
  // The stress the servo measures now, Pa (for progress during consolidation).
  virtual double controlledStress() const = 0;

  // The shear phase's samples as columns, and its final metrics.
  virtual std::vector<Column> shearTable() const = 0;
  struct Metric {
    std::string name;
    double value;
    std::string unit;
  };
  virtual std::vector<Metric> metrics() const = 0;
  // Per-cycle table (cyclic tests only).
  virtual std::vector<Column> cycleTable() const { return {}; }

  // Everything the driver remembers between steps, for checkpoints.
  virtual void saveState(StateWriter& out) const = 0;
  virtual void loadState(StateReader& in) = 0;
};

}  // namespace dem
