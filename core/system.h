// The simulation: particles, walls, a contact law and the neighbour lists, and
// the time step that ties them together. It knows nothing of lab tests; the
// protocols drive it by moving walls and reading measurements.
#pragma once

#include <omp.h>

#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "cell_grid.h"
#include "contact_laws.h"
#include "fused_loop.h"
#include "integrator.h"
#include "pair_list.h"
#include "particle_store.h"
#include "particle_update.h"
#include "timed_choice.h"
#include "wall_contact_list.h"
#include "walls.h"

namespace dem {

// One part of what a system holds in memory.
struct MemoryPart {
  std::string_view what;
  std::size_t bytes;
};

// A time step the case asked for that the system cannot integrate stably.
class TimeStepError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SystemParams {
  double skin = 0.0;  // m, Verlet skin: pairs within this gap are candidates
  // The force list's gap as a fraction of the skin, in (0, 1]: candidates
  // closer than it are evaluated, and the list is refreshed from the
  // candidates when a particle has moved half of it. 1: every candidate.
  // A twentieth: a refresh costs about 64 ns per particle (15k race packing,
  // 1 thread), and a list of nearly only contacts is the smallest and fastest.
  double force_gap_fraction = 0.05;
  double mass_scale = 1.0;                            // density scaling factor for inertia (1: none), -
  double local_damping = 0.0;                         // PFC local damping coefficient alpha, -
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();  // m/s^2
  // Reorder the particles along the cell grid at the first search, after
  // every edit, and when the order has worn (System::kOrderCheckInterval).
  bool sort_by_cell = true;
  // Number every layer of cells across the longest axis in turn (as the
  // middle ones always are), not along the Morton curve: an order whose
  // neighbours lie within about a layer of each other, in which
  // System::run takes waves of steps (step_wave.h). On a Zen 5 the single
  // steps of 512k and 1M spheres ran 4-15 % slower in it on two threads and
  // 1-3 % on one, and the waves on one thread 2-24 % faster than single
  // steps on the Morton curve (docs/performance.md, "Waves of steps").
  bool layered_cells = false;
};

class StateReader;
class StateWriter;

class System {
 public:
  System(ContactLaw law, SystemParams params);

  // --- Particles. Structural changes take effect at the next step.
  // Mutable access: a caller that moves particles by hand must call
  // invalidateNeighbours(), and the next step measures their displacement
  // in any case (displacement_watch.h), as every step did before.
  ParticleStore& particles() {
    step_travel_ = std::numeric_limits<double>::infinity();
    return particles_;
  }
  const ParticleStore& particles() const { return particles_; }
  std::size_t addParticle(const NewParticle& p);
  // Deletes the particles whose stable ids are listed; histories of the others survive.
  void removeParticles(std::span<const std::int64_t> ids);
  // Call after moving particles or growing radii by hand: the next step rebuilds.
  void invalidateNeighbours() { rebuild_requested_ = true; }

  // --- Walls. Index is stable; a protocol keeps the indices it created.
  std::size_t addWall(const Wall& w);
  std::vector<Wall>& walls() { return walls_; }
  const std::vector<Wall>& walls() const { return walls_; }

  // --- Time step.
  // A fixed step; refused (TimeStepError) when above the critical step of the
  // scaled system. The message names both numbers.
  void setTimeStep(double dt);
  // The step follows the critical step times safety, re-evaluated at every neighbour build.
  void useAutomaticTimeStep(double safety);
  double timeStep() const { return motion_.dt; }
  // Critical step of the scaled system for the current contacts, s:
  // min over particles of sqrt(m / k_translational) and sqrt(I / k_rotational),
  // with k summed over the particle's contacts (an equal sphere when it has none).
  double criticalTimeStep() const;

  // Density scaling of every particle's mass and inertia. Velocities and
  // spins scale by old / new, so momentum is kept and no kinetic energy is
  // added: with the same velocities a raise by 7e5 (a case's automatic
  // scaling at the start of consolidation) made the spins left from
  // generation 7e5 times as energetic as they were, enough to blow the
  // packing apart where they rubbed.
  void setMassScale(double scale);
  double massScale() const { return params_.mass_scale; }
  void setLocalDamping(double alpha) { motion_.local_damping = params_.local_damping = alpha; }
  void setGravity(const Eigen::Vector3d& g) { motion_.gravity = params_.gravity = g; }
  const SystemParams& params() const { return params_; }
  const ContactLaw& law() const { return law_; }
  void setLaw(ContactLaw law);

  // --- Running.
  // The step runs its pair forces and its particle motion as two passes over
  // all particles, or fused, block by block, so that beyond the L3 the slot
  // results stay in cache (fused_step.h). Both give the same bits, so the
  // choice is one of speed only: by default (Automatic) the step is fused
  // from kFusedStepFromParticles particles on, and at any size on one thread.
  enum class StepSchedule { Automatic, TwoPasses, Fused };
  // On a Zen 5 with 2 threads, fused was 6 % slower at 8k particles
  // (presumably as a thread waits for its neighbour's rows that reach into its
  // range, over few blocks), level to 4.5 % faster in the 12k cyclic case, 3 %
  // faster at 15k, within 2 % at 30k and 6 % faster at 128k; on one thread,
  // which waits for nobody, as fast or faster from 8k to 1M
  // (docs/performance.md).
  static constexpr std::size_t kFusedStepFromParticles = 10000;
  void setStepSchedule(StepSchedule schedule) { schedule_ = schedule; }
  // Whether the next step runs fused (on the threads omp_get_max_threads()
  // gives; a small system's steps on one thread run fused whatever it says,
  // as on a team of one).
  bool fusedPasses() const {
    if (schedule_ != StepSchedule::Automatic) return schedule_ == StepSchedule::Fused;
    return particles_.size() >= kFusedStepFromParticles || omp_get_max_threads() == 1;
  }
  // Where the fused step forwards the results of far pairs to their gather
  // (forwarded_results.h): beyond `beyond_particles` particles, the slots
  // whose members lie more than `distance` apart in the store. By default
  // kForwardFarResultsBeyondParticles and kForwardDistance; the same bits
  // either way (tests set it to reach the forwarding in small systems).
  void setFarResultsForwarding(std::size_t beyond_particles, std::size_t distance) {
    fused_loop_.forward_beyond_particles = beyond_particles;
    fused_loop_.forward_distance = distance;
  }
  // Beyond how many particles the fused step's blocks are kLargeBlockSize
  // (parallel.h) instead of kBlockSize: by default kLargeBlocksBeyondParticles;
  // the same bits either way (tests set it to reach large blocks in small systems).
  void setLargeFusedBlocks(std::size_t beyond_particles) {
    fused_loop_.large_blocks_beyond_particles = beyond_particles;
  }
  // Which steps leave their pair forces in the force list (PairList::result),
  // where measurements and outputs read them: every step (the default), or,
  // WhenAsked, the steps after keepPairForcesOfNextStep() and those that keep
  // them anyway; the others, when they forward far results (above), keep
  // them in rings of slots that stay in cache (result_rings.h): the 1M step
  // 9-13 % faster. The same bits either way. A measurement that reads pair
  // forces which the last step did not keep throws (pairForcesCurrent). A
  // request is for one step: before a measurement at the end of run(n), ask
  // before its last step (run(n - 1), keepPairForcesOfNextStep(), step()).
  enum class PairForces { EveryStep, WhenAsked };
  void setPairForcesKept(PairForces kept) { pair_forces_kept_ = kept; }
  void keepPairForcesOfNextStep() { pair_forces_asked_ = true; }
  // Whether the force list holds the pair forces of the last step (or of computeForces).
  bool pairForcesCurrent() const { return pair_forces_current_; }
  // The slots in each thread's ring (a power of 2) and the blocks its pair
  // pass may run ahead (result_rings.h), for tests that reach the rings'
  // bounds in small systems; always_run_ahead: as far as it may at every block.
  void setResultRings(std::size_t slots, std::size_t run_ahead_blocks, bool always_run_ahead = false);
  // The step measures the particles' displacement since the force list's
  // refresh only when a bound of it could reach what the lists allow
  // (displacement_watch.h), or at every step. The same bits either way.
  enum class DisplacementWatch { Bounded, EveryStep };
  void setDisplacementWatch(DisplacementWatch watch) { watch_ = watch; }
  // Measures of the displacement so far: steps that measured it, and
  // measures of a bound that looked stale (not saved in checkpoints).
  std::uint64_t displacementMeasures() const { return displacement_measures_; }
  // The largest squared displacement of a particle since the force list's
  // refresh, or a bound of it, m^2.
  double displacementBound2() const { return max_displacement2_; }
  // A system of up to kTeamChoiceUpToParticles particles runs some of its
  // steps on one thread, when a trial finds that faster than the whole team
  // (timed_choice.h): small systems pay more for the parallel region's fork and
  // join and for the lines the threads hand each other than a thread's half of
  // the work saves. On a Zen 5 whose cores were far apart (300-450 ns a round
  // trip) the 673 spheres of the quick NGI case sheared 46 % faster on one
  // thread than on two, while the 1613 of the quick triaxial case ran 13 %
  // slower on one, and the race's packing tiled to 2k particles 14 % slower
  // (docs/performance.md, "A small system's step on one thread"). The bits do
  // not depend on the team, so neither does any result.
  static constexpr std::size_t kTeamChoiceUpToParticles = 4096;
  // The first trial comes once the system has settled (the whole team's first
  // steps, with their cold caches and untaught split, made a trial at step 0
  // choose one thread where the whole team was 20 % faster), then one every
  // kTeamChoicePeriod steps. A trial times whole steps, neighbour lists
  // included: where rebuilds are frequent (a specimen's growth) two threads
  // build them faster, which a trial of the passes alone missed (it chose one
  // thread there, and the quick NGI case took 5-6 % longer). The whole team must
  // take more than 1.1 times as long as one thread: a wrong choice costs a period.
  static constexpr std::uint64_t kTeamChoiceFirstTrial = 1024;
  static constexpr std::uint64_t kTeamChoicePeriod = 2048;
  static constexpr double kTeamChoiceMargin = 0.1;
  // Steps so far that ran on one thread while more were to hand (not state:
  // a count for tests and benchmarks).
  std::uint64_t stepsOnOneThread() const { return steps_alone_; }
  // The particles are put in the cell grid's order at the first cell search,
  // at every search after an edit, and at a check every kOrderCheckInterval
  // steps when more than kOrderBreaksAllowed of them have come out of it;
  // a search the skin asks for keeps their order. When such a search falls
  // depends on the force list's refreshes and the displacement bound
  // (displacement_watch.h), and a sum in another order has other bits; so
  // with a fixed time step the bits depend on the positions alone, never on
  // when the lists were rebuilt (test WhenTheListsAreSearchedNeverChangesTheBits;
  // until 2026-12-24 every search sorted). The automatic time step is
  // re-evaluated at every search, and so follows their timing.
  static constexpr std::uint64_t kOrderCheckInterval = 500;
  static constexpr double kOrderBreaksAllowed = 1.0 / 64.0;
  void step();
  // Runs `steps` steps; where it may, kWaveSteps of them at a time in one
  // sweep over the particles (step_wave.h), which gives the bits of the
  // steps one at a time. Automatic: in waves from kWavesFromParticles
  // particles on a team of one (beyond the L3, where the fronts after the
  // first find in cache what the first brought in); Always: at any size, on
  // one thread whatever the team (for tests); Never: one step at a time.
  // Automatic waves need the layered order (SystemParams::layered_cells; on
  // the Morton curve a few pairs join particles half the system apart, and
  // the fronts could not overlap). A wave needs a fixed time step and walls
  // that move less in a wave than a quarter of the force list's gap, and
  // does not span an order check.
  enum class WaveSchedule { Automatic, Always, Never };
  static constexpr std::size_t kWavesFromParticles = 131072;
  void setWaveSchedule(WaveSchedule schedule) { wave_schedule_ = schedule; }
  // SystemParams::layered_cells; the next step sorts the particles anew.
  void setLayeredCells(bool layered) {
    params_.layered_cells = layered;
    rebuild_requested_ = true;
  }
  void run(std::uint64_t steps);
  // Waves run so far, the lists' updates within them, and the cell searches
  // among those (not state: counts for tests and benchmarks). A wave that
  // throws (step_wave.h) leaves the particles at the steps their fronts had
  // reached: the system is then fit for nothing but its error message.
  std::uint64_t waveCount() const { return waves_; }
  std::uint64_t updatesInWaves() const { return updates_in_waves_; }
  std::uint64_t searchesInWaves() const { return searches_in_waves_; }
  double time() const { return time_; }
  std::uint64_t stepCount() const { return steps_; }
  // Cell searches (rebuilds of the candidate list) and refreshes of the force list from it.
  std::uint64_t rebuildCount() const { return rebuilds_; }
  std::uint64_t refreshCount() const { return refreshes_; }

  // --- State for measurements and output.
  // True when the neighbour lists describe the present particles (no edit,
  // addition or deletion since the last build). Measurements require it.
  bool neighboursCurrent() const { return !rebuild_requested_; }
  // The force list: every pair touching at the last updateNeighbours (which
  // each step calls first) is in it (see pair_list.h); the wall contact list
  // the same for sphere-wall contacts (wall_contact_list.h).
  const PairList& pairs() const { return pairs_; }
  const CandidateList& candidates() const { return candidates_; }
  const WallCandidateList& wallCandidates() const { return wall_candidates_; }
  const WallContactList& wallContacts() const { return wall_contacts_; }
  // Brings the neighbour lists up to date now (a step does this by itself).
  void updateNeighbours();
  // Recomputes forces for the current positions without moving anything, so
  // measurements see the present state (for example right after setup).
  void computeForces();

  // Bytes held between steps by particles, neighbour lists, wall contacts and
  // positions at the builds (allocated capacity, not only what is in use), in
  // total and by part. The cell grid exists only during a search.
  std::size_t memoryBytes() const;
  std::vector<MemoryPart> memoryBreakdown() const;

  // For the passes run on their own (tests, benchmarks): what they may change
  // is the histories and results. Pairs added, removed or reordered would
  // keep the list's serial, under which the fused step keeps what it found of
  // the list's structure (fused_loop.h): such a list needs a new serial.
  PairList& mutablePairs() { return pairs_; }
  WallContactList& mutableWallContacts() { return wall_contacts_; }

 private:
  // Checkpoints (system_state.h) read and restore every member below.
  friend void saveSystemState(const System& s, StateWriter& out);
  friend void loadSystemState(System& s, StateReader& in);

  // Whether the lists are stale after a largest displacement of
  // sqrt(displacement2) since the refresh (m^2).
  bool neighboursStale(double displacement2) const;
  bool wallsPastHalfSkin(double wall_steps) const;
  bool forceListStale(double displacement2, double wall_steps) const;
  bool stepMeasuresDisplacement() const;
  double measureDisplacement2();
  void recordTravel(const PassDisplacement& d, bool measured);
  double forceGap() const { return params_.force_gap_fraction * params_.skin; }
  void revalidateTimeStep();
  void spellOutIndexAtBuild();
  // A cell search with the grid of the present positions; sorts the
  // particles into its order when `sort`.
  void rebuild(CellGrid grid, bool sort);
  CellGrid gridOfPositions() const;
  // At the scheduled checks, a sort when the order has worn (kOrderCheckInterval).
  void keepCellOrder();
  // Whether the next kWaveSteps steps may run as a wave, before and after
  // the lists are brought up to date.
  bool waveMayStart() const;
  bool waveListsHold() const;
  // The largest squared displacement since the refresh the lists allow a
  // particle in a wave (m^2).
  double waveAllowance2() const;
  void stepWave();
  // The lists updated in a wave with the walls of its front (step_wave.h);
  // returns the new allowance.
  double updateListsInWave(std::vector<Wall>& walls_of_front);
  void refreshForceList();
  // The walls' totals from the last pass's chunk totals (the fused step's
  // threads sum them themselves: FusedLoop::wallTotals).
  void reduceWallForces();
  // Sets each wall's force, moment, contacts and stiffness sum from its totals (one per wall).
  void applyWallTotals(const std::vector<WallTotals>& sums);
  double maxRadius() const;

  ContactLaw law_;
  SystemParams params_;
  MotionParams motion_;
  ParticleStore particles_;
  std::vector<Wall> walls_;
  CandidateList candidates_;
  PairList pairs_;
  WallCandidateList wall_candidates_;
  WallContactList wall_contacts_;
  // Index at the last build of each current particle (-1: added since);
  // empty while no particle has been added or deleted since.
  AlignedVector<std::int32_t> index_at_build_;
  bool rebuild_requested_ = true;
  // Largest squared displacement of a particle since the force list was
  // built, m^2: measured, or a bound of it (displacement_watch.h).
  double max_displacement2_ = 0.0;
  // Not state, as neither changes the bits: what max_displacement2_ is (a
  // measure, or a build's zero, which the next bound adds the measure's
  // rounding to; a step's bound, measured before it decides anything; or
  // loaded, either, and so both), and a bound of the largest distance a
  // particle moved in the last step (m; infinite after a load, or after
  // mutable access to the particles, so that the next step measures).
  enum class DisplacementKnown { Measured, Bound, Loaded };
  DisplacementKnown displacement_known_ = DisplacementKnown::Measured;
  double step_travel_ = std::numeric_limits<double>::infinity();
  // Positions at the cell search and at the last force-list build, and the
  // largest displacement from the search at that build (m): the candidates
  // hold while that plus the displacement since the refresh stays below half the skin.
  BuildPositions built_at_;
  // How the step's two passes split their blocks between the threads (not
  // state: a tuning learnt from the last steps, with no effect on the bits).
  SteadyLoop<> pair_loop_;
  SteadyLoop<PassDisplacement> particle_loop_;
  FusedLoop fused_loop_;
  std::vector<WallTotals> wall_sums_;                // reduceWallForces' running sums (not state: rewritten each step)
  StepSchedule schedule_ = StepSchedule::Automatic;  // a choice of schedule, not state: same bits either way
  WaveSchedule wave_schedule_ = WaveSchedule::Automatic;                    // likewise
  std::uint64_t waves_ = 0, updates_in_waves_ = 0, searches_in_waves_ = 0;  // not state: see waveCount
  // The waves' reach of the candidates (waveReach), found for the force list
  // of this PairList::serial (not state: found again after a load).
  std::vector<std::size_t> wave_reach_;
  std::uint64_t wave_reach_list_ = 0;
  // First way: the whole team (not state: same bits either way).
  TimedChoice team_choice_{{kTeamChoicePeriod, kTeamChoiceFirstTrial, kTeamChoiceMargin}};
  std::uint64_t steps_alone_ = 0;  // not state: see stepsOnOneThread
  double travel_before_refresh_ = 0.0;
  double auto_dt_safety_ = 0.0;  // > 0: automatic time step
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  std::uint64_t rebuilds_ = 0;
  std::uint64_t refreshes_ = 0;
  DisplacementWatch watch_ = DisplacementWatch::Bounded;  // a choice of work, not state: same bits either way
  PairForces pair_forces_kept_ = PairForces::EveryStep;   // a choice of work, not state: same bits either way
  bool pair_forces_asked_ = false;                        // keepPairForcesOfNextStep() since the last step
  bool pair_forces_current_ = true;                       // see pairForcesCurrent
  PastResults pastResults() const { return pair_forces_current_ ? PastResults::Current : PastResults::Stale; }
  std::uint64_t displacement_measures_ = 0;  // not state: a count for benchmarks and tests
};

}  // namespace dem
