#include "system.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "fused_step.h"
#include "pair_forces.h"
#include "step_wave.h"

namespace dem {

System::System(ContactLaw law, SystemParams params) : law_(std::move(law)), params_(params) {
  if (!(params_.skin > 0.0)) throw std::invalid_argument("neighbour skin must be positive (m)");
  if (!(params_.force_gap_fraction > 0.0 && params_.force_gap_fraction <= 1.0))
    throw std::invalid_argument("force list gap fraction must be in (0, 1] (a fraction of the skin)");
  if (!(params_.mass_scale >= 1.0)) throw std::invalid_argument("mass scale must be >= 1");
  if (!(params_.local_damping >= 0.0 && params_.local_damping < 1.0))
    throw std::invalid_argument("local damping coefficient must be in [0, 1)");
  motion_.local_damping = params_.local_damping;
  motion_.gravity = params_.gravity;
}

// Empty stands for "every particle where it was at the last build"; an
// addition or deletion writes the map out first.
void System::spellOutIndexAtBuild() {
  if (!index_at_build_.empty() || particles_.size() == 0) return;
  index_at_build_.resize(particles_.size());
  for (std::size_t i = 0; i < particles_.size(); ++i) index_at_build_[i] = static_cast<std::int32_t>(i);
}

std::size_t System::addParticle(const NewParticle& p) {
  spellOutIndexAtBuild();
  const std::size_t i = particles_.add(p, params_.mass_scale);
  index_at_build_.push_back(-1);
  rebuild_requested_ = true;
  return i;
}

void System::removeParticles(std::span<const std::int64_t> ids) {
  const std::unordered_set<std::int64_t> doomed(ids.begin(), ids.end());
  AlignedVector<std::int32_t> keep;
  keep.reserve(particles_.size());
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (!doomed.count(particles_.ids()[i])) keep.push_back(static_cast<std::int32_t>(i));
  spellOutIndexAtBuild();
  particles_.permute(keep);
  AlignedVector<std::int32_t> at_build(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k) at_build[k] = index_at_build_[static_cast<std::size_t>(keep[k])];
  index_at_build_.swap(at_build);
  rebuild_requested_ = true;
}

std::size_t System::addWall(const Wall& w) {
  if (!(w.stiffness > 0.0)) throw std::invalid_argument("wall '" + w.name + "': stiffness must be positive (N/m)");
  walls_.push_back(w);
  rebuild_requested_ = true;
  return walls_.size() - 1;
}

void System::setLaw(ContactLaw law) {
  const bool same_history = historySize(law) == historySize(law_);
  law_ = std::move(law);
  if (!same_history) {
    candidates_ = CandidateList{};
    pairs_ = PairList{};
    wall_candidates_ = WallCandidateList{};
    wall_contacts_ = WallContactList{};
  }
  rebuild_requested_ = true;
  revalidateTimeStep();
}

void System::setMassScale(double scale) {
  if (!(scale >= 1.0)) throw std::invalid_argument("mass scale must be >= 1");
  const double kept = params_.mass_scale / scale;
  params_.mass_scale = scale;
  particles_.applyMassScale(scale);
  if (kept != 1.0) particles_.scaleMotion(kept);
  revalidateTimeStep();
}

// After a change of masses or stiffness the step must still be stable: an
// automatic step follows, a fixed one is checked again.
void System::revalidateTimeStep() {
  if (auto_dt_safety_ > 0.0) {
    useAutomaticTimeStep(auto_dt_safety_);
  } else if (motion_.dt > 0.0) {
    setTimeStep(motion_.dt);
  }
}

double System::maxRadius() const {
  double r_max = 0.0;
  const auto r = particles_.radius();
  for (std::size_t i = 0; i < particles_.size(); ++i) r_max = std::max(r_max, r[i]);
  return r_max;
}

// The candidates (and the wall contacts, built with the same skin) hold while
// no particle can have moved half the skin since the cell search.
bool System::neighboursStale(double displacement2) const {
  if (rebuild_requested_) return true;
  const double half_skin = 0.5 * params_.skin;
  // Less the rounding of the single-precision offsets behind max_displacement2_.
  const double particle_bound = half_skin - BuildPositions::kOffsetRounding * params_.skin;
  if (travel_before_refresh_ + std::sqrt(displacement2) > particle_bound) return true;
  return wallsPastHalfSkin(0.0);
}

// `wall_steps`: as if each wall had gone that many steps further at its velocity.
bool System::wallsPastHalfSkin(double wall_steps) const {
  for (const Wall& w : walls_)
    if (w.travel_since_build + (wall_steps > 0.0 ? wall_steps * w.stepTravel(motion_.dt) : 0.0) > 0.5 * params_.skin)
      return true;
  return false;
}

// The force list holds while no particle can have moved half the gap since the
// refresh. The wall contact list holds while no wall has moved, with the
// farthest particle, as far as its nearest candidate left out was: a wall far
// from every sphere may race ahead without refreshes (a servo approaching).
// `wall_steps`: as if each wall had gone that many steps further at its velocity.
bool System::forceListStale(double displacement2, double wall_steps) const {
  const double rounding = BuildPositions::kOffsetRounding * params_.skin;
  // Less the offsets' rounding, so that no particle ever moves more than half the gap unseen.
  const double half_gap = std::max(0.0, 0.5 * forceGap() - rounding);
  if (displacement2 > half_gap * half_gap) return true;
  const std::vector<double>& least_clearance = wall_contacts_.least_clearance;
  if (least_clearance.size() != walls_.size()) return true;
  const double particle_travel = std::sqrt(displacement2) + rounding;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const double ahead = wall_steps > 0.0 ? wall_steps * walls_[w].stepTravel(motion_.dt) : 0.0;
    if (walls_[w].travel_since_refresh + ahead + particle_travel >= least_clearance[w]) return true;
  }
  return false;
}

void System::updateNeighbours() {
  // A bound that looks stale is measured first: the displacement itself
  // decides, so that refreshes and rebuilds fall where measuring every step
  // puts them (displacement_watch.h). A requested rebuild needs no measure
  // (and the build positions may no longer match the particles).
  if (!rebuild_requested_ && displacement_known_ != DisplacementKnown::Measured &&
      (neighboursStale(max_displacement2_) || forceListStale(max_displacement2_, 0.0))) {
    max_displacement2_ = measureDisplacement2();
    displacement_known_ = DisplacementKnown::Measured;
    ++displacement_measures_;
  }
  if (neighboursStale(max_displacement2_)) {
    // Sorted only after an edit (and at the first search): the order then
    // changes at the same step whenever the lists are searched.
    rebuild(gridOfPositions(), rebuild_requested_ && params_.sort_by_cell);
  } else if (forceListStale(max_displacement2_, 0.0)) {
    refreshForceList();
  }
}

// Whether the coming step's pass should measure the displacement: when the
// bound after the step could make the lists look stale. Its move is taken as
// twice the last step's, and the walls two steps on; a step that moves more
// only leaves a bound that is measured at the next updateNeighbours.
bool System::stepMeasuresDisplacement() const {
  if (watch_ == DisplacementWatch::EveryStep) return true;
  const double ahead = std::sqrt(max_displacement2_) + 2.0 * step_travel_;
  return neighboursStale(ahead * ahead) || forceListStale(ahead * ahead, 2.0);
}

double System::measureDisplacement2() {
  const detail::ParticleKernelView v = detail::particleKernelView(pairs_, built_at_, particles_, true);
  return reduceBlocks(
      particles_.size(), 0.0,
      [&](std::size_t begin, std::size_t end) {
        double m = 0.0;
        for (std::size_t i = begin; i < end; ++i) m = std::max(m, detail::displacementSinceRefresh2(v, i));
        return m;
      },
      [](double a, double b) { return std::max(a, b); });
}

void System::recordTravel(const PassDisplacement& d, bool measured) {
  step_travel_ = std::sqrt(d.step2);
  if (measured) {
    max_displacement2_ = d.since_refresh2;
    ++displacement_measures_;
  } else {
    // A bound that starts from a measure (or a build's zero) takes on the measure's rounding once.
    const bool from_bound = displacement_known_ == DisplacementKnown::Bound;
    const double slack = from_bound ? 0.0 : BuildPositions::kOffsetRounding * params_.skin;
    const double bound = boundAfterStep(std::sqrt(max_displacement2_), d.step2, slack);
    // Squared and rounded up, so that its root is never below the bound.
    max_displacement2_ = bound * bound * (1.0 + 0x1p-50);
  }
  displacement_known_ = measured ? DisplacementKnown::Measured : DisplacementKnown::Bound;
}

// The grid serves one search only: between searches its memory is free.
CellGrid System::gridOfPositions() const {
  CellGrid grid;
  grid.build(particles_.pos(0), particles_.pos(1), particles_.pos(2), particles_.size(),
             2.0 * maxRadius() + params_.skin, params_.layered_cells);
  return grid;
}

void System::keepCellOrder() {
  if (!params_.sort_by_cell || rebuild_requested_ || steps_ == 0 || steps_ % kOrderCheckInterval != 0) return;
  CellGrid grid = gridOfPositions();
  const double breaks = static_cast<double>(grid.orderBreaks());
  if (breaks > kOrderBreaksAllowed * static_cast<double>(particles_.size())) rebuild(std::move(grid), true);
}

void System::rebuild(CellGrid grid, bool sort) {
  const std::size_t n = particles_.size();
  // Empty while every particle is where the last build put it: the lists are
  // then built in the same order (pair_list.h keeps what carries a force).
  const bool same_order = index_at_build_.empty() && !sort;
  AlignedVector<std::int32_t> new_to_old;
  if (!same_order) spellOutIndexAtBuild(), new_to_old = index_at_build_;
  if (sort) {
    const auto order = grid.sortedOrder();
    particles_.permute(order);
    for (std::size_t k = 0; k < n; ++k) new_to_old[k] = index_at_build_[static_cast<std::size_t>(order[k])];
    grid.adoptSortedOrder();
  }
  particles_.releaseSlack();

  const int h = historySize(law_);
  buildCandidateList(particles_, grid, params_.skin, candidates_);
  PairList fresh_pairs;
  buildPairList(particles_, candidates_, forceGap(), h, new_to_old, pairs_, fresh_pairs, pastResults());
  pairs_ = std::move(fresh_pairs);
  buildWallCandidateList(particles_, walls_, params_.skin, wall_candidates_);
  WallContactList fresh_walls;
  buildWallContactList(particles_, walls_, wall_candidates_, forceGap(), h, new_to_old, wall_contacts_, fresh_walls);
  fresh_walls.chunk_totals.swap(wall_contacts_.chunk_totals);  // scratch: sized for the walls and chunks
  fresh_walls.chunk_touched.swap(wall_contacts_.chunk_touched);
  wall_contacts_ = std::move(fresh_walls);

  built_at_.reset(particles_);
  AlignedVector<std::int32_t>().swap(index_at_build_);  // every particle where it was built
  for (Wall& w : walls_) w.travel_since_build = w.travel_since_refresh = 0.0;
  max_displacement2_ = 0.0;
  displacement_known_ = DisplacementKnown::Measured;
  travel_before_refresh_ = 0.0;
  rebuild_requested_ = false;
  ++rebuilds_;
  if (auto_dt_safety_ > 0.0) motion_.dt = auto_dt_safety_ * criticalTimeStep();
}

// The particles are in the order of the last cell search; only the force list
// and the positions it was built at change.
void System::refreshForceList() {
  const std::size_t n = particles_.size();
  const auto x = particles_.pos(0), y = particles_.pos(1), z = particles_.pos(2);
  const double *sx = built_at_.search[0].data(), *sy = built_at_.search[1].data(), *sz = built_at_.search[2].data();
  float *ox = built_at_.refresh_offset[0].data(), *oy = built_at_.refresh_offset[1].data(),
        *oz = built_at_.refresh_offset[2].data();
  // One pass: the new offsets from the search, and the largest travel since it.
  const double travel2 = reduceBlocks(
      n, 0.0,
      [&](std::size_t begin, std::size_t end) {
        double m = 0.0;
        for (std::size_t i = begin; i < end; ++i) {
          const double dx = x[i] - sx[i], dy = y[i] - sy[i], dz = z[i] - sz[i];
          ox[i] = static_cast<float>(dx), oy[i] = static_cast<float>(dy), oz[i] = static_cast<float>(dz);
          m = std::max(m, dx * dx + dy * dy + dz * dz);
        }
        return m;
      },
      [](double a, double b) { return std::max(a, b); });
  travel_before_refresh_ = std::sqrt(travel2);
  // In the list's own arrays where they hold the new list; a fresh one where it grew.
  if (!refreshPairList(particles_, candidates_, forceGap(), historySize(law_), pairs_, pastResults())) {
    PairList fresh_pairs;
    buildPairList(particles_, candidates_, forceGap(), historySize(law_), {}, pairs_, fresh_pairs, pastResults());
    pairs_ = std::move(fresh_pairs);
  }
  WallContactList fresh_walls;
  buildWallContactList(particles_, walls_, wall_candidates_, forceGap(), historySize(law_), {}, wall_contacts_,
                       fresh_walls);
  fresh_walls.chunk_totals.swap(wall_contacts_.chunk_totals);
  fresh_walls.chunk_touched.swap(wall_contacts_.chunk_touched);
  wall_contacts_ = std::move(fresh_walls);
  for (Wall& w : walls_) w.travel_since_refresh = 0.0;
  max_displacement2_ = 0.0;
  displacement_known_ = DisplacementKnown::Measured;
  ++refreshes_;
}

void System::reduceWallForces() {
  // Chunk totals in chunk order (each summed in entry order by the particle
  // pass, wall_forces.h): the order is fixed whatever the threads.
  const std::size_t count = walls_.size();
  std::vector<WallTotals>& sums = wall_sums_;  // a member: no allocation in the step
  sums.assign(count, WallTotals{});
  if (count > 0) addChunkTotals(wall_contacts_, count, 0, wall_contacts_.chunk_totals.size() / count, sums.data());
  applyWallTotals(sums);
}

void System::applyWallTotals(const std::vector<WallTotals>& sums) {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const WallTotals& sum = sums[w];
    Wall& wall = walls_[w];
    wall.force = Eigen::Vector3d(sum.force[0], sum.force[1], sum.force[2]);
    wall.moment = Eigen::Vector3d(sum.moment[0], sum.moment[1], sum.moment[2]);
    wall.contact_count = static_cast<int>(sum.contacts);
    wall.contact_stiffness_sum = sum.stiffness_sum;
    wall.normal_force = sum.normal_force;
  }
}

void System::step() {
  if (!(motion_.dt > 0.0)) throw TimeStepError("no time step set: call setTimeStep or useAutomaticTimeStep");
  // A small system's step on the whole team or on one thread, as the last
  // trial found faster; not inside a parallel region, whose nested teams the
  // trial could not time for what they are.
  const int threads = omp_get_max_threads();
  const bool may_go_alone = threads > 1 && particles_.size() <= kTeamChoiceUpToParticles && !omp_in_parallel();
  const bool alone = may_go_alone && !team_choice_.firstWay(steps_);
  const ScopedTeam team(alone ? 1 : threads);
  steps_alone_ += alone;
  const double start = may_go_alone ? omp_get_wtime() : 0.0;
  keepCellOrder();
  updateNeighbours();
  const bool measure = stepMeasuresDisplacement();
  const bool keep_pair_forces = pair_forces_kept_ == PairForces::EveryStep || pair_forces_asked_;
  pair_forces_current_ = false;  // until the step has computed them
  const bool fused = fusedPasses();
  const PassDisplacement travel = std::visit(
      [&](const auto& law) {
        if (fused)
          return fusedStep(law, motion_, walls_, pairs_, wall_contacts_, built_at_, particles_, fused_loop_, measure,
                           keep_pair_forces);
        computePairForces(law, particles_, pairs_, motion_.dt, &pair_loop_);
        return updateParticles(law, motion_, walls_, pairs_, wall_contacts_, built_at_, particles_, measure,
                               &particle_loop_);
      },
      law_);
  recordTravel(travel, measure);
  pair_forces_current_ = !fused || fused_loop_.results_in_list;
  pair_forces_asked_ = false;
  if (fused) {
    applyWallTotals(fused_loop_.wallTotals());  // summed by the threads (fused_step.h)
  } else {
    reduceWallForces();
  }
  for (Wall& w : walls_) w.advance(motion_.dt);
  if (may_go_alone) team_choice_.record(steps_, omp_get_wtime() - start);
  time_ += motion_.dt;
  ++steps_;
}

void System::run(std::uint64_t steps) {
  while (steps > 0) {
    if (steps >= static_cast<std::uint64_t>(kWaveSteps) && waveMayStart()) {
      stepWave();
      steps -= static_cast<std::uint64_t>(kWaveSteps);
    } else {
      step();
      --steps;
    }
  }
}

bool System::waveMayStart() const {
  if (wave_schedule_ == WaveSchedule::Never || particles_.size() == 0) return false;
  // Automatic: where the fronts can overlap (in the layered order their
  // reach is about a layer of cells; on the Morton curve or unsorted, about
  // the whole system).
  if (wave_schedule_ == WaveSchedule::Automatic &&
      (particles_.size() < kWavesFromParticles || omp_get_max_threads() != 1 || omp_in_parallel() ||
       !params_.sort_by_cell || !params_.layered_cells))
    return false;
  if (!(motion_.dt > 0.0) || auto_dt_safety_ > 0.0 || rebuild_requested_) return false;
  // No order check after the wave's first step (keepCellOrder runs before it).
  for (std::uint64_t s = steps_ + 1; params_.sort_by_cell && s < steps_ + kWaveSteps; ++s)
    if (s % kOrderCheckInterval == 0) return false;
  // Walls slow enough that lists updated at one front's walls hold for every front's.
  const double rounding = BuildPositions::kOffsetRounding * params_.skin;
  for (const Wall& w : walls_)
    if (!(kWaveSteps * w.stepTravel(motion_.dt) < 0.25 * forceGap() - rounding)) return false;
  return true;
}

double System::waveAllowance2() const {
  const double rounding = BuildPositions::kOffsetRounding * params_.skin;
  const double half_gap = std::max(0.0, 0.5 * forceGap() - rounding);
  const double to_search = std::max(0.0, 0.5 * params_.skin - rounding - travel_before_refresh_);
  const double allowed = std::min(half_gap, to_search);
  return allowed * allowed;
}

// With the lists just brought up to date: that the wall lists hold for
// every front's walls while no particle moves beyond the allowance.
bool System::waveListsHold() const {
  return !forceListStale(waveAllowance2(), kWaveSteps) && !wallsPastHalfSkin(kWaveSteps);
}

void System::stepWave() {
  const ScopedTeam team(1);
  keepCellOrder();
  updateNeighbours();
  if (!waveListsHold()) {
    for (int k = 0; k < kWaveSteps; ++k) step();
    return;
  }
  std::vector<std::vector<Wall>> walls_at(static_cast<std::size_t>(kWaveSteps), walls_);
  for (std::size_t k = 1; k < walls_at.size(); ++k)
    for (Wall& w : walls_at[k])
      for (std::size_t j = 0; j < k; ++j) w.advance(motion_.dt);
  const WaveParts parts{particles_, pairs_, candidates_, wall_contacts_, built_at_};
  // The fronts write the force list, and an update within the wave (never
  // before front 0 has passed the rows it reads) must keep the pairs whose
  // results a later front has yet to gather: current by then, whatever the
  // step before the wave kept.
  pair_forces_current_ = true;
  // The fronts' reach, kept while the force list stays (and so the
  // candidates: a loaded or refreshed list has a new serial).
  const std::size_t blocks = (particles_.size() + kBlockSize - 1) / kBlockSize;
  if (wave_reach_list_ != pairs_.serial || wave_reach_.size() != blocks)
    wave_reach_ = waveReach(candidates_, particles_.size());
  WaveStart start;
  start.bound = std::sqrt(max_displacement2_);
  start.from_measure = displacement_known_ != DisplacementKnown::Bound;
  start.slack = BuildPositions::kOffsetRounding * params_.skin;
  int last_search_front = -1;
  const WaveOutcome outcome = std::visit(
      [&](const auto& law) {
        return dem::stepWave(law, motion_, walls_at, parts, wave_reach_, start, waveAllowance2(), [&](int front) {
          const std::uint64_t searches = rebuilds_;
          const double allowance = updateListsInWave(walls_at[static_cast<std::size_t>(front)]);
          if (rebuilds_ != searches) last_search_front = front, ++searches_in_waves_;
          return allowance;
        });
      },
      law_);
  wave_reach_list_ = pairs_.serial;
  step_travel_ = std::sqrt(outcome.last_step2);
  max_displacement2_ = outcome.displacement_bound2;
  displacement_known_ = DisplacementKnown::Bound;
  reduceWallForces();
  for (int k = 0; k < kWaveSteps; ++k) {
    for (Wall& w : walls_) w.advance(motion_.dt);
    time_ += motion_.dt;
  }
  // The walls' travel since the lists' last refresh and search in the wave,
  // made with the walls of their fronts.
  for (Wall& w : walls_) {
    const double step_travel = w.stepTravel(motion_.dt);
    if (outcome.last_update_front >= 0) w.travel_since_refresh = (kWaveSteps - outcome.last_update_front) * step_travel;
    if (last_search_front >= 0) w.travel_since_build = (kWaveSteps - last_search_front) * step_travel;
  }
  steps_ += kWaveSteps;
  ++waves_;
  pair_forces_asked_ = false;
  updates_in_waves_ += static_cast<std::uint64_t>(outcome.updates);
}

// A search only when the particles' travel since the last asks for one,
// and then in their present order (a sort would give other bits than the
// steps one at a time).
double System::updateListsInWave(std::vector<Wall>& walls_of_front) {
  // The lists are built against the walls of the front's step; the swap is
  // undone however the update ends.
  struct Swapped {
    std::vector<Wall>& a;
    std::vector<Wall>& b;
    ~Swapped() { a.swap(b); }
  };
  walls_.swap(walls_of_front);
  const Swapped undo{walls_, walls_of_front};
  max_displacement2_ = measureDisplacement2();
  displacement_known_ = DisplacementKnown::Measured;
  ++displacement_measures_;
  if (neighboursStale(max_displacement2_)) {
    rebuild(gridOfPositions(), false);
  } else {
    refreshForceList();
  }
  return waveAllowance2();
}

void System::computeForces() {
  updateNeighbours();
  // A step of zero length: forces for the present state, and no motion (every
  // increment is multiplied by dt = 0). The pass would still turn the stored
  // shear into today's tangent plane, so the histories are put back as they were.
  const auto pair_history = pairs_.history;
  const std::vector<AlignedVector<double>> wall_history = wall_contacts_.history;
  MotionParams still = motion_;
  still.dt = 0.0;
  std::visit(
      [&](const auto& law) {
        computePairForces(law, particles_, pairs_, 0.0);
        updateParticles(law, still, walls_, pairs_, wall_contacts_, built_at_, particles_, false);
      },
      law_);
  pairs_.history = pair_history;
  wall_contacts_.history = wall_history;
  pair_forces_current_ = true;
  reduceWallForces();
}

void System::setResultRings(std::size_t slots, std::size_t run_ahead_blocks, bool always_run_ahead) {
  if (slots == 0 || (slots & (slots - 1)) != 0)
    throw std::invalid_argument("result ring slots: " + std::to_string(slots) + " is not a power of 2");
  if (run_ahead_blocks == 0) throw std::invalid_argument("result rings: the pair pass runs at least one block ahead");
  fused_loop_.rings.release();
  fused_loop_.rings.slots = slots, fused_loop_.rings.run_ahead_blocks = run_ahead_blocks;
  fused_loop_.rings.always_run_ahead = always_run_ahead;
}

double System::criticalTimeStep() const {
  const std::size_t n = particles_.size();
  if (n == 0) return std::numeric_limits<double>::infinity();
  if (!neighboursCurrent())
    throw std::logic_error("critical time step: neighbour lists are stale; call updateNeighbours() first");
  const auto r = particles_.radius();
  const auto inv_m = particles_.invMass();
  const auto inv_i = particles_.invInertia();
  const auto x = particles_.pos(0);
  const auto y = particles_.pos(1);
  const auto z = particles_.pos(2);
  return std::visit(
      [&](const auto& law) {
        auto touching = [&](std::size_t a, std::size_t b) {
          const double dx = x[b] - x[a], dy = y[b] - y[a], dz = z[b] - z[a];
          const double reach = r[a] + r[b];
          return dx * dx + dy * dy + dz * dz < reach * reach;
        };
        return reduceBlocks(
            n, std::numeric_limits<double>::infinity(),
            [&](std::size_t begin, std::size_t end) {
              double dt_min = std::numeric_limits<double>::infinity();
              for (std::size_t i = begin; i < end; ++i) {
                double k_trans = 0.0, k_shear = 0.0;
                auto add = [&](double kn) {
                  k_trans += kn + law.shearStiffness(kn);
                  k_shear += law.shearStiffness(kn);
                };
                if (i + 1 < pairs_.row_start.size()) {
                  for (std::int32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
                    const std::size_t j = static_cast<std::size_t>(pairs_.second[static_cast<std::size_t>(k)]);
                    if (touching(i, j)) add(law.pairNormalStiffness(r[i], r[j]));
                  }
                  for (std::int32_t s = pairs_.partner_start[i]; s < pairs_.partner_start[i + 1]; ++s) {
                    const std::size_t k = static_cast<std::size_t>(pairs_.partner_slot[static_cast<std::size_t>(s)]);
                    const std::size_t j = static_cast<std::size_t>(pairs_.first[k]);
                    if (touching(i, j)) add(law.pairNormalStiffness(r[i], r[j]));
                  }
                  for (std::int32_t k = wall_contacts_.row_start[i]; k < wall_contacts_.row_start[i + 1]; ++k) {
                    const std::size_t wi = static_cast<std::size_t>(wall_contacts_.wall[static_cast<std::size_t>(k)]);
                    const Wall& w = walls_[wi];
                    const WallGap gap = contactGap(walls_, wall_contacts_.row(i), wi, particles_.position(i), r[i]);
                    if (gap.applies && gap.distance < r[i]) add(law.wallNormalStiffness(r[i], w.stiffness));
                  }
                }
                if (k_trans == 0.0) add(law.pairNormalStiffness(r[i], r[i]));
                const double dt_trans = std::sqrt(1.0 / (inv_m[i] * k_trans));
                const double dt_rot = std::sqrt(1.0 / (inv_i[i] * k_shear * r[i] * r[i]));
                dt_min = std::min({dt_min, dt_trans, dt_rot});
              }
              return dt_min;
            },
            [](double a, double b) { return std::min(a, b); });
      },
      law_);
}

std::vector<MemoryPart> System::memoryBreakdown() const {
  const ParticleStore& store = particles_;
  std::size_t particle_columns = bytesOf(store.rawFlags()) + bytesOf(store.rawIds());
  for (std::size_t k = 0; k < ParticleStore::kArrayCount; ++k) particle_columns += bytesOf(store.rawArray(k));
  std::size_t history = 0, wall_contacts = 0, positions_at_builds = 0;
  for (const auto& h : pairs_.history) history += bytesOf(h);
  wall_contacts += bytesOf(wall_contacts_.row_start) + bytesOf(wall_contacts_.wall) +
                   bytesOf(wall_contacts_.stiffness) + bytesOf(wall_contacts_.normal_force) +
                   bytesOf(wall_contacts_.chunk_totals) + bytesOf(wall_contacts_.chunk_touched);
  for (const auto& h : wall_contacts_.history) wall_contacts += bytesOf(h);
  wall_contacts += bytesOf(wall_candidates_.particle) + bytesOf(wall_candidates_.wall);
  std::size_t handed_results = 0;
  for (const HandedResults& h : fused_loop_.handed) handed_results += bytesOf(h.slot) + bytesOf(h.result);
  std::size_t cut_lines = 0;
  for (const CutLines& c : fused_loop_.cut_lines) cut_lines += bytesOf(c.record_line);
  const std::size_t forwarded_results = fused_loop_.forwarded.bytes();
  const std::size_t result_rings = fused_loop_.rings.bytes();
  for (int c = 0; c < 3; ++c) {
    wall_contacts += bytesOf(wall_contacts_.force[c]) + bytesOf(wall_contacts_.moment[c]);
    positions_at_builds += bytesOf(built_at_.search[c]) + bytesOf(built_at_.refresh_offset[c]);
  }
  return {
      {"particles", particle_columns},
      {"candidates", bytesOf(candidates_.second) + bytesOf(candidates_.row_start)},
      {"force_list_index", bytesOf(pairs_.first) + bytesOf(pairs_.second) + bytesOf(pairs_.row_start) +
                               bytesOf(pairs_.partner_start) + bytesOf(pairs_.partner_slot)},
      {"force_list_results", bytesOf(pairs_.result)},
      {"force_list_history", history},
      {"wall_contacts", wall_contacts},
      {"positions_at_builds", positions_at_builds},
      {"index_at_build", bytesOf(index_at_build_)},
      {"handed_results", handed_results},
      {"cut_lines", cut_lines},
      {"forwarded_results", forwarded_results},
      {"result_rings", result_rings},
  };
}

std::size_t System::memoryBytes() const {
  std::size_t b = 0;
  for (const MemoryPart& part : memoryBreakdown()) b += part.bytes;
  return b;
}

void System::setTimeStep(double dt) {
  if (!(dt > 0.0)) throw TimeStepError("time step must be positive, got " + std::to_string(dt) + " s");
  updateNeighbours();
  const double critical = criticalTimeStep();
  if (dt > critical) {
    std::ostringstream msg;
    msg.precision(4);
    msg << "time step " << dt << " s exceeds the critical step " << critical << " s of this system (mass scale "
        << params_.mass_scale << "); use a step at or below the critical one, or raise the mass scale by at least "
        << (dt / critical) * (dt / critical) << "x";
    throw TimeStepError(msg.str());
  }
  auto_dt_safety_ = 0.0;
  motion_.dt = dt;
}

void System::useAutomaticTimeStep(double safety) {
  if (!(safety > 0.0 && safety <= 1.0)) throw TimeStepError("time step safety factor must be in (0, 1]");
  auto_dt_safety_ = safety;
  updateNeighbours();
  motion_.dt = safety * criticalTimeStep();
}

}  // namespace dem
