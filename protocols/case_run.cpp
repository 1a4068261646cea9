#include "case_run.h"

#include <fcntl.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "build_info.h"
#include "case_setup.h"
#include "folder_lock.h"
#include "health.h"
#include "measurements.h"
#include "progress.h"
#include "results_file.h"
#include "specimen_store.h"
#include "state_stream.h"
#include "stop_request.h"
#include "system_state.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

enum Stage : std::int32_t { kGenerate = 0, kConsolidate = 1, kShear = 2, kFinished = 3 };
const char* const kStageNames[] = {"generate", "consolidate", "shear", "finished"};

// One consolidation of the preparation: after generation, after a deletion,
// or the final one before shear.
struct PreparationRow {
  double round = 0;                       // 0, 1, 2 ...
  double deletion = 0;                    // 1 when the round followed a deletion
  double particles = 0;                   // -
  double porosity = 0;                    // - , at the end of the consolidation, where the case measures it
  double porosity_container = 0;          // - , of the whole container
  double steps = 0;                       // steps the consolidation took
  double mean_stress = 0;                 // Pa, Love-Weber
  double coordination = 0;                // mechanical (rattlers excluded), -
  double fabric[6] = {0, 0, 0, 0, 0, 0};  // xx, yy, zz, xy, xz, yz, -
};

// Which consolidation is running. Between deletion rounds equilibrium is
// relaxed (specimen.round_unbalanced_ratio): only the porosity is measured
// there. The last one goes on to consolidation.unbalanced_ratio, or before
// constant-volume cycling ends in holds at fixed height that do.
enum ConsolidationKind : std::int32_t { kRound = 0, kFinalWithHold = 1, kFinal = 2 };

// What the runner remembers between chunks (saved in checkpoints as it is).
struct RunnerState {
  std::int32_t stage = kGenerate;
  std::int32_t loosen_rounds = 0;
  std::int32_t strict_consolidation = 0;  // the present consolidation: a ConsolidationKind
  std::int32_t specimen_shared = 0;       // 1: generation and consolidation come from the specimen store
  std::uint64_t snapshots = 0;
  std::uint64_t particles_generated = 0;
  std::uint64_t particles_deleted = 0;
  std::uint64_t steps[3] = {0, 0, 0};  // per stage
  double wall_s[3] = {0, 0, 0};        // per stage, s of wall clock (not counting lost work)
  double porosity_generated = 0.0;
  double deletion_from = 0.0, deletion_aim = 0.0;  // porosity before the last deletion and the one it aimed at
  double compaction_share = 0.0;                   // share of a deletion's loosening that reconsolidation takes back, -
  double time_step = 0.0, mass_scale = 1.0, critical_step = 0.0;
  double inertial_number = 0.0;
  std::int64_t started_unix = 0;
};

std::string utcText(std::int64_t unix_time) {
  const std::time_t t = static_cast<std::time_t>(unix_time);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Writes bytes to path through a temporary name, flushed to disk first, so a
// kill leaves either the old file or the new one, never half of one.
void writeFileAtomically(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw RunError("cannot write " + tmp.string() + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n <= 0) {
      ::close(fd);
      throw RunError("cannot write " + tmp.string() + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  fs::rename(tmp, path);
}

// The specimen region less a layer of one largest particle diameter along
// every wall, where the walls loosen the packing.
Region interiorRegion(const Region& specimen, double radius_max) {
  const double layer = 2.0 * radius_max;
  return Region::cylinder(specimen.centre_x, specimen.centre_y, specimen.radius - layer, specimen.z_lo + layer,
                          specimen.z_hi - layer);
}

std::string shortNumber(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

ParticleSnapshot takeSnapshot(const System& system, const std::string& phase, bool contacts) {
  const ParticleStore& p = system.particles();
  ParticleSnapshot s;
  s.step = system.stepCount();
  s.time = system.time();
  s.phase = phase;
  const std::size_t n = p.size();
  s.position.resize(3 * n), s.velocity.resize(3 * n), s.angular_velocity.resize(3 * n);
  s.radius.resize(n);
  s.id.assign(p.ids(), p.ids() + n);
  for (std::size_t i = 0; i < n; ++i) s.radius[i] = p.radius()[i];
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      s.position[3 * i + c] = p.pos(c)[i];
      s.velocity[3 * i + c] = p.vel(c)[i];
      s.angular_velocity[3 * i + c] = p.angVel(c)[i];
    }
  if (contacts && system.neighboursCurrent()) {
    requirePairForces(system);
    const PairList& pairs = system.pairs();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      if (!pairs.carriesForce(k)) continue;
      s.contact_pairs.push_back(pairs.first[k]);
      s.contact_pairs.push_back(pairs.second[k]);
      for (int c = 0; c < 3; ++c) s.contact_force.push_back(pairs.result[k].force[c]);
    }
  }
  return s;
}

class Runner {
 public:
  Runner(const Case& c, const RunOptions& o)
      : case_(c),
        options_(o),
        log_(o.log ? *o.log : std::cerr),
        progress_(log_, o.interactive, c.number("output.log_interval")),
        system_(makeCaseSystem(c)),
        apparatus_(buildApparatus(c, system_)) {}

  fs::path run();

 private:
  fs::path work() const { return options_.out_dir / "work"; }
  fs::path snapshotFile(std::uint64_t k) const {
    char name[32];
    std::snprintf(name, sizeof name, "snap_%05llu.h5", static_cast<unsigned long long>(k));
    return work() / "snapshots" / name;
  }

  void generate();
  void beginConsolidation();
  void beginConsolidation(std::int32_t kind);
  void beginFinalConsolidation();
  void applyEquilibriumRatio();
  void consolidationFinished();
  void beginShear();
  void runLongPhase(bool shear);
  std::string stateBytes() const;
  void readState(std::istream& in, const fs::path& path, bool specimen);
  void checkpoint();
  void loadCheckpoint();
  bool startFromStoredSpecimen();
  void storePreparedSpecimen();
  void snapshot(const std::string& phase);
  void checkHealth();
  void ensureStableStep();
  void applyShearTimeStep();
  fs::path finish();
  std::uint64_t particles() const { return system_.particles().size(); }

  const Case& case_;
  RunOptions options_;
  std::ostream& log_;
  ProgressReporter progress_;
  System system_;
  CaseApparatus apparatus_;
  std::unique_ptr<LabTest> test_;
  RunnerState state_;
  std::vector<PreparationRow> preparation_;
  std::chrono::steady_clock::time_point last_checkpoint_ = std::chrono::steady_clock::now();
  std::uint64_t last_checkpoint_step_ = 0;
};

void Runner::snapshot(const std::string& phase) {
  writeSnapshotFile(snapshotFile(state_.snapshots),
                    takeSnapshot(system_, phase, case_.flag("output.snapshot_contacts")));
  ++state_.snapshots;
}

void Runner::checkHealth() {
  const auto b = findBlowUp(system_, case_.number("numerics.max_overlap"));
  if (!b) return;
  const fs::path diag = options_.out_dir / "blowup_snapshot.h5";
  try {
    writeSnapshotFile(diag, takeSnapshot(system_, kStageNames[state_.stage], true));
  } catch (const std::exception&) {
  }
  std::ostringstream msg;
  msg << "the simulation blew up at step " << system_.stepCount() << " (" << kStageNames[state_.stage]
      << "): " << b->what << ". Likely cause: ";
  if (state_.stage == kGenerate)
    msg << "the growth jammed the spheres and kept expanding them (growth takes its own stable step); lower "
           "specimen.growth_friction or raise specimen.generation_porosity";
  else
    msg << (b->kind == BlowUp::Kind::NonFinite
                ? "a time step above the critical step, or a wall driven faster than the particles can follow"
                : "contacts too soft for the load or a step too large")
        << " (time step " << system_.timeStep() << " s, critical " << system_.criticalTimeStep() << " s, mass scale "
        << system_.massScale()
        << "); lower numerics.time_step, raise numerics.mass_scale or check consolidation.stress against "
           "material.contact_modulus";
  msg << ". Diagnostic snapshot: " << diag.string();
  throw RunError(msg.str());
}

// Contacts form as a loose specimen consolidates, and each one stiffens its
// particles: raise the mass scaling (never lower it) so the fixed step stays
// the case's share of the critical one.
void Runner::ensureStableStep() {
  const double safety = case_.number("numerics.time_step_safety");
  const double dt = system_.timeStep(), critical = system_.criticalTimeStep();
  if (dt <= safety * critical * (1.0 + 1e-12)) return;
  const double ratio = dt / (safety * critical);
  system_.setMassScale(system_.massScale() * ratio * ratio);
  state_.mass_scale = system_.massScale();
  state_.critical_step = system_.criticalTimeStep();
}

// The specimen is at rest when its shear begins, so a new step (and the
// density scaling that keeps it stable) changes nothing of its state.
void Runner::applyShearTimeStep() {
  if (case_.isAuto("numerics.shear_time_step")) return;
  const double dt = case_.number("numerics.shear_time_step");
  if (case_.isAuto("numerics.mass_scale")) {
    const double ratio = dt / system_.timeStep();
    system_.setMassScale(std::max(1.0, system_.massScale() * ratio * ratio));
  }
  system_.setTimeStep(dt);
  state_.time_step = dt;
  state_.mass_scale = system_.massScale();
  state_.critical_step = system_.criticalTimeStep();
}

void Runner::generate() {
  progress_.beginPhase("generate", 0);
  progress_.note("generate: growing the specimen (" + case_.name() + ")");
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t step0 = system_.stepCount();
  const SpecimenReport r = growSpecimen(system_, apparatus_.specimenRegion(system_), caseGrowth(case_));
  state_.particles_generated = r.particles;
  state_.porosity_generated = r.porosity;
  state_.steps[kGenerate] = system_.stepCount() - step0;
  state_.wall_s[kGenerate] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream s;
  s << "generate: " << r.particles << " spheres, porosity " << r.porosity << ", coordination "
    << r.mechanical_coordination << ", " << state_.steps[kGenerate] << " steps";
  progress_.note(s.str());
  checkHealth();
  const TimeStepChoice dt = applyLoadingNumerics(case_, system_);
  state_.time_step = dt.time_step;
  state_.mass_scale = dt.mass_scale;
  state_.critical_step = dt.critical_step;
  snapshot("generate");
  state_.stage = kConsolidate;
  beginConsolidation();
}

void Runner::beginConsolidation() {
  if (!test_) test_ = makeLabTest(case_, system_, apparatus_);
  // Without porosity control the first consolidation is the last one.
  if (case_.text("specimen.porosity_control") == "none")
    beginFinalConsolidation();
  else
    beginConsolidation(kRound);
}

void Runner::beginConsolidation(std::int32_t kind) {
  state_.strict_consolidation = kind;
  test_->beginConsolidation(kind == kFinalWithHold);
  applyEquilibriumRatio();
}

void Runner::beginFinalConsolidation() {
  // Only constant-volume cycling needs the specimen at rest with its caps fixed
  // (they stay fixed from the first cycle); the other tests keep the servo on.
  beginConsolidation(case_.test() == kCyclicSimpleShear ? kFinalWithHold : kFinal);
}

void Runner::applyEquilibriumRatio() {
  // Before cycling, the holds at fixed height bring the specimen to rest (to
  // the full ratio); the servo before them only has to reach the stress.
  const double full = case_.number("consolidation.unbalanced_ratio");
  test_->setEquilibriumRatio(
      state_.strict_consolidation == kFinal ? full : std::max(full, case_.number("specimen.round_unbalanced_ratio")));
}

// Consolidation ended: correct the porosity, loosen by deletion, or go on to shear.
void Runner::consolidationFinished() {
  const Region region = apparatus_.specimenRegion(system_);
  SpecimenReport r = describeSpecimen(system_, region);
  const double porosity_container = r.porosity;
  // The porosity the target refers to: of the whole container, or of its
  // interior away from the walls, where PFC users put measurement spheres.
  if (case_.text("specimen.porosity_region") == "interior")
    r.porosity = porosity(system_, interiorRegion(region, case_.number("material.radius_max")));
  PreparationRow row;
  row.round = static_cast<double>(preparation_.size());
  row.deletion = state_.loosen_rounds > 0 ? 1.0 : 0.0;
  row.particles = static_cast<double>(r.particles);
  row.porosity = r.porosity;
  row.porosity_container = porosity_container;
  double earlier_steps = 0.0;
  for (const PreparationRow& p : preparation_) earlier_steps += p.steps;
  row.steps = static_cast<double>(state_.steps[kConsolidate]) - earlier_steps;
  row.mean_stress = r.mean_stress;
  row.coordination = r.mechanical_coordination;
  const int fabric_index[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  for (int k = 0; k < 6; ++k) row.fabric[k] = r.fabric(fabric_index[k][0], fabric_index[k][1]);
  preparation_.push_back(row);
  std::ostringstream s;
  s << "consolidate: equilibrium at porosity " << r.porosity << " with " << r.particles << " spheres";
  progress_.note(s.str());

  const double tol = case_.number("specimen.porosity_tolerance");
  const double target = case_.number("specimen.porosity");
  const bool round = state_.strict_consolidation == kRound;
  if (case_.text("specimen.porosity_control") == "deletion") {
    // Too loose at a round's relaxed equilibrium: the final consolidation still
    // compacts it a little; too loose after that, nothing can help.
    if (r.porosity > target + tol && !round) {
      std::ostringstream m;
      m << "the consolidated specimen (porosity " << r.porosity << ") is looser than the target " << target
        << " and deletion can only loosen it; lower specimen.consolidation_friction (or "
           "specimen.generation_porosity, specimen.growth_friction)";
      throw RunError(m.str());
    }
    // Too dense, after a round or after the final consolidation's creep: delete.
    if (r.porosity < target - tol) {
      if (state_.loosen_rounds >= case_.integer("specimen.porosity_rounds")) {
        std::ostringstream m;
        m << "deletion did not bring the porosity to " << target << " within " << tol << " after "
          << state_.loosen_rounds << " rounds (now " << r.porosity << "); raise specimen.porosity_rounds";
        throw RunError(m.str());
      }
      // Reconsolidation takes back part of what a deletion loosens: aim past the
      // target by the share the last round lost (none at first: with friction, little).
      if (state_.loosen_rounds > 0 && state_.deletion_aim > state_.deletion_from)
        state_.compaction_share =
            std::clamp((state_.deletion_aim - r.porosity) / (state_.deletion_aim - state_.deletion_from), 0.0, 0.8);
      // Under-aim a little (0.85 of the share) so the rounds close in from below:
      // deletion cannot undo an overshoot.
      const double aim = r.porosity + (target - r.porosity) / (1.0 - 0.85 * state_.compaction_share);
      state_.deletion_from = r.porosity;
      state_.deletion_aim = aim;
      // Deletion picks spheres anywhere, which loosens the container and its
      // interior alike: aim the container at the same rise.
      const std::size_t deleted = loosenByDeletion(system_, region, porosity_container + (aim - r.porosity),
                                                   loosenSeed(case_, state_.loosen_rounds));
      state_.particles_deleted += deleted;
      // Reconsolidate with the material's friction: a frictionless packing
      // would close every hole the deletion left and return to its density.
      system_.setLaw(linearSpringLaw(caseLaw(case_, case_.number("material.friction"))));
      ++state_.loosen_rounds;
      s.str("");
      s << "consolidate: deleted " << deleted << " spheres, aiming at porosity " << aim << " (round "
        << state_.loosen_rounds << ")";
      progress_.note(s.str());
      system_.updateNeighbours();
      beginConsolidation(kRound);
      return;
    }
  }
  if (round) {
    // The specimen goes on with the material's friction, as after a deletion:
    // it is the friction it holds its stress with from here on.
    system_.setLaw(linearSpringLaw(caseLaw(case_, case_.number("material.friction"))));
    const std::string where =
        r.porosity > target + tol ? "porosity above the target at a relaxed equilibrium" : "porosity on target";
    progress_.note("consolidate: " + where +
                   (case_.test() == kCyclicSimpleShear
                        ? "; to full equilibrium, then holding the height until sigma_v stops relaxing"
                        : "; to full equilibrium"));
    beginFinalConsolidation();
    return;
  }
  snapshot("consolidate");
  state_.stage = kShear;
  storePreparedSpecimen();
  beginShear();
}

void Runner::beginShear() {
  system_.setLaw(linearSpringLaw(caseLaw(case_, case_.number("material.friction"))));
  applyShearTimeStep();
  // The first sample measures contacts: the lists must describe the present state.
  system_.computeForces();
  ensureStableStep();
  state_.inertial_number = test_->shearInertialNumber();
  const double bound = case_.number("numerics.max_inertial_number");
  if (state_.inertial_number > bound) {
    std::ostringstream m;
    m << "the shear is not quasi-static: with the mass scaling the consolidated specimen needs for the step to "
         "stay stable ("
      << system_.massScale() << "), its inertial number is " << state_.inertial_number << ", above the bound " << bound
      << "; lower numerics.time_step (or numerics.shear_time_step) or the loading rate";
    throw RunError(m.str());
  }
  test_->beginShear();
}

void Runner::runLongPhase(bool shear) {
  const Stage stage = shear ? kShear : kConsolidate;
  progress_.beginPhase(kStageNames[stage], particles(), state_.steps[stage], shear ? test_->shearProgress() : 0.0);
  const std::uint64_t snapshot_every = static_cast<std::uint64_t>(case_.integer("output.snapshot_every"));
  const std::uint64_t checkpoint_steps = static_cast<std::uint64_t>(case_.integer("output.checkpoint_steps"));
  const double checkpoint_s = case_.number("output.checkpoint_interval");
  constexpr std::uint64_t kChunk = 500;
  bool done = false;
  while (!done) {
    std::uint64_t chunk = kChunk;
    // Land exactly on snapshot steps of the shear phase.
    if (shear && snapshot_every > 0) chunk = std::min(chunk, snapshot_every - state_.steps[kShear] % snapshot_every);
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t step0 = system_.stepCount();
    done = shear ? test_->advanceShear(chunk) : test_->advanceConsolidation(chunk);
    state_.steps[stage] += system_.stepCount() - step0;
    state_.wall_s[stage] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    checkHealth();
    if (!shear) ensureStableStep();
    if (shear && snapshot_every > 0 && state_.steps[kShear] % snapshot_every == 0 && !done) snapshot("shear");
    if (shear)
      progress_.update(state_.steps[kShear], test_->shearProgress(), test_->keyQuantity());
    else
      progress_.update(state_.steps[kConsolidate], -1.0,
                       {"stress", test_->controlledStress() / 1e3,
                        "kPa of " + formatQuantity(test_->consolidationStress(), Dimension::Stress) +
                            ", unbalanced-force ratio " + shortNumber(unbalancedForceRatio(system_))});
    const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_).count();
    const bool by_steps = checkpoint_steps > 0 && system_.stepCount() - last_checkpoint_step_ >= checkpoint_steps;
    if (!done && (by_steps || since >= checkpoint_s)) checkpoint();
    if (!done && stopRequested()) {
      checkpoint();
      progress_.endPhase();
      std::ostringstream m;
      m << "stopped on request at step " << system_.stepCount() << " (" << kStageNames[stage] << "); the checkpoint in "
        << options_.out_dir.string() << " holds everything: continue with --resume";
      throw RunStopped(m.str());
    }
  }
  progress_.endPhase();
  if (shear) {
    snapshot("shear");
    state_.stage = kFinished;
  } else {
    consolidationFinished();
  }
  checkpoint();
}

std::string Runner::stateBytes() const {
  std::ostringstream bytes(std::ios::binary);
  StateWriter w(bytes);
  w.writeString("case", case_.resolvedToml());
  w.write("runner", state_);
  w.writeVector("preparation", preparation_);
  saveSystemState(system_, w);
  w.writeBool("has_test", test_ != nullptr);
  if (test_) test_->saveState(w);
  w.finish();
  return bytes.str();
}

void Runner::checkpoint() {
  writeFileAtomically(checkpointPath(options_.out_dir), stateBytes());
  last_checkpoint_ = std::chrono::steady_clock::now();
  last_checkpoint_step_ = system_.stepCount();
  std::ostringstream s;
  s << "checkpoint: " << kStageNames[state_.stage] << ", step " << system_.stepCount() << ", " << state_.snapshots
    << " snapshots";
  progress_.note(s.str());
}

// A checkpoint of this case's run, or (specimen) a stored specimen of a case
// with the same preparation.
void Runner::readState(std::istream& in, const fs::path& path, bool specimen) {
  try {
    StateReader r(in, StateReader::remainingBytes(in));
    const std::string stored = r.readString("case");
    if (specimen) {
      if (Case::fromText(stored, "stored specimen").preparationToml() != case_.preparationToml())
        throw RunError("the stored specimen " + path.string() + " was prepared by a different case");
    } else if (!isSameCase(stored, case_)) {
      throw RunError("the checkpoint in " + options_.out_dir.string() +
                     " belongs to a different case (the resolved case differs); resume with the case and --set "
                     "values it started with, or start over with --force");
    }
    state_ = r.read<RunnerState>("runner");
    r.readVector("preparation", preparation_);
    loadSystemState(system_, r);
    if (r.readBool("has_test")) {
      test_ = makeLabTest(case_, system_, apparatus_);
      test_->loadState(r);
      if (state_.stage == kConsolidate) applyEquilibriumRatio();
    }
    r.finish();
  } catch (const StateError& e) {
    throw RunError((specimen ? "the stored specimen " : "the checkpoint ") + path.string() +
                   " cannot be used: " + e.what() + (specimen ? "; delete its folder" : "; start over with --force"));
  } catch (const CaseError& e) {
    throw RunError("the stored specimen " + path.string() + " holds a case this build cannot read (" + e.what() +
                   "); delete its folder");
  }
}

void Runner::loadCheckpoint() {
  const fs::path path = checkpointPath(options_.out_dir);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RunError("cannot read the checkpoint " + path.string());
  readState(in, path, false);
  // Snapshots written after the checkpoint belong to work that is redone.
  for (std::uint64_t k = state_.snapshots;; ++k) {
    if (!fs::exists(snapshotFile(k))) break;
    fs::remove(snapshotFile(k));
  }
  last_checkpoint_step_ = system_.stepCount();
  std::ostringstream s;
  s << "resume: " << kStageNames[state_.stage] << " from step " << system_.stepCount();
  progress_.note(s.str());
}

// A run whose preparation is in the store starts its shear from there: the
// same bits it would have reached itself (tested), without the hours.
bool Runner::startFromStoredSpecimen() {
  if (options_.specimen_store.empty()) return false;
  const std::optional<StoredSpecimen> stored = findStoredSpecimen(options_.specimen_store, case_);
  if (!stored) return false;
  std::istringstream in(stored->state, std::ios::binary);
  readState(in, stored->folder, true);
  if (state_.stage != kShear || stored->snapshots.size() != state_.snapshots)
    throw RunError("the stored specimen " + stored->folder.string() +
                   " is not a consolidated specimen with its snapshots; delete its folder");
  for (std::size_t k = 0; k < stored->snapshots.size(); ++k)
    fs::copy_file(stored->snapshots[k], snapshotFile(k), fs::copy_options::overwrite_existing);
  state_.specimen_shared = 1;
  state_.started_unix = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::ostringstream s;
  s << "specimen: " << static_cast<std::uint64_t>(preparation_.back().particles) << " spheres at porosity "
    << preparation_.back().porosity << ", prepared by a run with the same preparation, from "
    << stored->folder.string();
  progress_.note(s.str());
  beginShear();
  return true;
}

void Runner::storePreparedSpecimen() {
  if (options_.specimen_store.empty() || state_.specimen_shared) return;
  std::vector<fs::path> snapshots;
  for (std::uint64_t k = 0; k < state_.snapshots; ++k) snapshots.push_back(snapshotFile(k));
  // Storing only saves later runs time: a failure does not stop this one.
  try {
    const fs::path folder = storeSpecimen(options_.specimen_store, case_, stateBytes(), snapshots);
    progress_.note("specimen: kept for runs with the same preparation in " + folder.string());
  } catch (const std::exception& e) {
    progress_.note(std::string("specimen: not kept (") + e.what() + ")");
  }
}

fs::path Runner::finish() {
  ResultMetadata meta;
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  meta.attributes = {{"case_name", case_.name()},
                     {"test", case_.testName()},
                     {"seed", std::to_string(case_.integer("case.seed"))},
                     {"dem_version", "0.1.0"},
                     {"git_commit", gitCommit()},
                     {"build", buildDescription()},
                     {"threads", std::to_string(omp_get_max_threads())},
                     {"specimen_key", preparationKey(case_)},
                     {"started_utc", utcText(state_.started_unix)},
                     {"finished_utc", utcText(now)}};
  meta.case_text = case_.resolvedToml();

  std::vector<Table> tables;
  tables.push_back({case_.test() == kCyclicSimpleShear ? "cyclic" : "shear", test_->shearTable()});
  if (auto cycles = test_->cycleTable(); !cycles.empty()) tables.push_back({"cycles", std::move(cycles)});
  Table prep{"preparation",
             {{"round", "-", {}},
              {"after_deletion", "-", {}},
              {"particles", "-", {}},
              {"porosity", "-", {}},
              {"mean_stress", "Pa", {}},
              {"coordination", "-", {}},
              {"porosity_container", "-", {}},
              {"steps", "-", {}}}};
  for (const PreparationRow& row : preparation_) {
    const double values[] = {row.round,       row.deletion,     row.particles,          row.porosity,
                             row.mean_stress, row.coordination, row.porosity_container, row.steps};
    for (std::size_t c = 0; c < prep.columns.size(); ++c) prep.columns[c].values.push_back(values[c]);
  }
  tables.push_back(prep);

  std::vector<Scalar> summary;
  auto add = [&](const std::string& name, double value, const std::string& unit) {
    summary.push_back({name, unit, value});
  };
  const PreparationRow& consolidated = preparation_.back();
  add("particles", consolidated.particles, "-");
  add("particles_generated", static_cast<double>(state_.particles_generated), "-");
  add("particles_deleted", static_cast<double>(state_.particles_deleted), "-");
  add("porosity_generated", state_.porosity_generated, "-");
  add("porosity", consolidated.porosity, "-");
  add("porosity_container", consolidated.porosity_container, "-");
  add("mean_stress_consolidated", consolidated.mean_stress, "Pa");
  // The specimen report before shear: coordination and fabric tensor (issue 4).
  add("coordination", consolidated.coordination, "-");
  const char* fabric_names[6] = {"fabric_xx", "fabric_yy", "fabric_zz", "fabric_xy", "fabric_xz", "fabric_yz"};
  for (int k = 0; k < 6; ++k) add(fabric_names[k], consolidated.fabric[k], "-");
  add("time_step", state_.time_step, "s");
  add("mass_scale", state_.mass_scale, "-");
  add("critical_step", state_.critical_step, "s");
  add("inertial_number", state_.inertial_number, "-");
  for (const LabTest::Metric& m : test_->metrics()) add(m.name, m.value, m.unit);
  const char* names[] = {"generation", "consolidation", "shear"};
  double wall = 0.0, particle_steps = 0.0;
  for (int s = 0; s < 3; ++s) {
    add(std::string("steps_") + names[s], static_cast<double>(state_.steps[s]), "-");
    add(std::string("wall_s_") + names[s], state_.wall_s[s], "s");
    wall += state_.wall_s[s];
  }
  particle_steps = static_cast<double>(state_.steps[kShear]) * consolidated.particles;
  add("wall_s", wall, "s");
  // A shared specimen's preparation was paid for by the run that stored it.
  add("specimen_shared", state_.specimen_shared, "-");
  add("wall_s_run", state_.specimen_shared ? state_.wall_s[kShear] : wall, "s");
  add("shear_particle_steps_per_s", state_.wall_s[kShear] > 0 ? particle_steps / state_.wall_s[kShear] : 0.0, "1/s");

  std::vector<fs::path> snapshots;
  for (std::uint64_t k = 0; k < state_.snapshots; ++k) snapshots.push_back(snapshotFile(k));
  const fs::path result = resultPath(options_.out_dir);
  writeResultFile(result, meta, tables, summary, snapshots);
  fs::remove_all(work());
  std::ostringstream s;
  s << "done: " << result.string() << " (" << wall << " s of computing)";
  progress_.note(s.str());
  return result;
}

fs::path Runner::run() {
  if (options_.threads > 0) omp_set_num_threads(options_.threads);
  fs::create_directories(work() / "snapshots");
  if (options_.resume && fs::exists(checkpointPath(options_.out_dir))) {
    loadCheckpoint();
  } else if (startFromStoredSpecimen()) {
    checkpoint();
  } else {
    state_.started_unix = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    generate();
    checkpoint();
  }
  while (state_.stage != kFinished) runLongPhase(state_.stage == kShear);
  return finish();
}

// The folder must be writable before any work is done.
void prepareFolder(const RunOptions& o) {
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw RunError("cannot create the output folder " + o.out_dir.string() + ": " + ec.message());
  const fs::path probe = o.out_dir / ".write_probe";
  {
    std::ofstream p(probe);
    if (!p) throw RunError("the output folder " + o.out_dir.string() + " is not writable");
  }
  fs::remove(probe);
}

}  // namespace

fs::path resultPath(const fs::path& out_dir) { return out_dir / "result.h5"; }
fs::path checkpointPath(const fs::path& out_dir) { return out_dir / "work" / "checkpoint.bin"; }

RunOutcome runCase(const Case& c, const RunOptions& o) {
  if (o.out_dir.empty()) throw RunError("no output folder given (--out DIR)");
  prepareFolder(o);
  const FolderLock lock(o.out_dir);
  const fs::path result = resultPath(o.out_dir);
  const bool has_result = fs::exists(result), has_checkpoint = fs::exists(checkpointPath(o.out_dir));
  if (o.force) {
    fs::remove(result);
    fs::remove(fs::path(result).replace_extension(".xmf"));
    fs::remove_all(o.out_dir / "work");
  } else if (has_result && isCompleteResult(result)) {
    if (o.resume) return {result, true};
    throw RunError(o.out_dir.string() + " already holds a finished run (" + result.string() +
                   "); use another --out folder, or --force to run it again");
  } else if (has_checkpoint && !o.resume) {
    throw RunError(o.out_dir.string() +
                   " holds an unfinished run; continue it with --resume, or start over with --force");
  }
  Runner runner(c, o);
  return {runner.run(), false};
}

}  // namespace dem
