#include "system_state.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <utility>

namespace dem {

namespace {

constexpr std::uint32_t kSystemStateVersion = 7;  // 2: walls save their stack id; 3: the two-level neighbour lists;
                                                  // 4: no force, torque or inertia columns, float refresh
                                                  //    offsets, no candidates.first, index_at_build may be empty;
                                                  // 5: wall candidates, walls' travel since the refresh and
                                                  //    the least clearance of their candidates left out;
                                                  // 6: params.layered_cells;
                                                  // 7: whether the force list holds the last step's
                                                  //    pair forces, and whether the next step keeps them
// More history columns than any law could have: anything above is damage.
constexpr std::uint64_t kMaxHistoryColumns = 64;

// A member added to one of these without a line below would silently be lost
// on resume; a change of size catches most additions (not those that fit in
// padding). The sizes are those of libstdc++ on x86-64.
#if defined(__GLIBCXX__) && defined(__x86_64__)
static_assert(sizeof(Wall) == 336, "Wall changed: save and load the new field below, then update this size");
static_assert(sizeof(SystemParams) == 64, "SystemParams changed: save and load the new field below");
static_assert(sizeof(MotionParams) == 40, "MotionParams changed: save and load the new field below");
static_assert(sizeof(LinearSpringParams) == 56, "LinearSpringParams changed: save and load the new field below");
static_assert(sizeof(PairList) == 176, "PairList changed: save and load the new array below");
static_assert(sizeof(WallContactList) == 336, "WallContactList changed: save and load the new array below");
static_assert(sizeof(WallCandidateList) == 48, "WallCandidateList changed: save and load the new array below");
// (pair_loop_, particle_loop_ and fused_loop_ are not saved: a split of the
// work between threads and whether to hand results over, learnt again in a
// few steps, the lines across the threads' cut and the walls' running sums
// (rewritten by every fused step), and the forwarded far results, found again for a loaded list,
// with where to forward them (setFarResultsForwarding, a choice of speed);
// nor is schedule_, an order of the work, nor wall_sums_, the
// scratch of reduceWallForces. Neither has any effect
// on the results. PairList::serial
// is not saved either: a loaded list is a new list, with a new serial; nor
// WallContactList::chunk_totals and chunk_touched, rewritten by every pass before they are read;
// nor displacement_known_, step_travel_, watch_ and displacement_measures_:
// when the step measures the displacement changes no bit (displacement_watch.h);
// nor team_choice_ and steps_alone_: the team a step runs on changes no bit;
// nor pair_forces_kept_, a choice of where the steps leave their results (the
// rings are the fused step's, like the forwarded results, their test knob
// always_run_ahead included: not saved); nor the fused step's block size and
// where it grows (setLargeFusedBlocks), an order of the work;
// nor wave_schedule_, waves_, updates_in_waves_, searches_in_waves_, wave_reach_ and
// wave_reach_list_ (found again for a loaded list, which has a new serial): a wave gives the bits of its
// steps one at a time (step_wave.h).)
static_assert(sizeof(System) == 2552,
              "System changed: save and load the new member below (or note why it need not be)");
#endif

// The particle store holds real columns, flags and ids; a field of another
// kind needs its own blocks here.
static_assert([] {
  for (const FieldSpec& f : kParticleFields)
    if (f.type != FieldType::Float64 && f.field != ParticleField::Flags && f.field != ParticleField::Id) return false;
  return true;
}());

// The clock and counters of a System, staged on load.
struct Clock {
  double time = 0.0;
  std::uint64_t steps = 0;
  std::uint64_t rebuilds = 0;
  std::uint64_t refreshes = 0;
  double auto_dt_safety = 0.0;
  double max_displacement2 = 0.0;
  double travel_before_refresh = 0.0;
  bool rebuild_requested = true;
  bool pair_forces_current = true;
  bool pair_forces_asked = false;
};

// Saver and Loader share one list of fields per struct (the transfer*
// functions below), so what is written and what is read cannot drift apart.
struct Saver {
  StateWriter& w;
  template <StateElement T>
  void operator()(std::string_view name, const T& v) {
    w.write(name, v);
  }
  void operator()(std::string_view name, const bool& v) { w.writeBool(name, v); }
  void operator()(std::string_view name, const std::string& v) { w.writeString(name, v); }
  void operator()(std::string_view name, const Eigen::Vector3d& v) { w.writeBlock(name, v.data(), sizeof(double), 3); }
  template <class E>
  void operator()(std::string_view name, const E& v, E /*last*/) {
    w.writeEnum(name, v);
  }
  template <StateElement T, class A>
  void operator()(std::string_view name, const std::vector<T, A>& v) {
    w.writeVector(name, v);
  }
  template <class Column>
  void columns(std::string_view name, const std::vector<Column>& cols) {
    const std::string prefix(name);
    w.write(prefix + ".columns", static_cast<std::uint64_t>(cols.size()));
    for (std::size_t q = 0; q < cols.size(); ++q) w.writeVector(prefix + "." + std::to_string(q), cols[q]);
  }
};

struct Loader {
  StateReader& r;
  template <StateElement T>
  void operator()(std::string_view name, T& v) {
    v = r.read<T>(name);
  }
  void operator()(std::string_view name, bool& v) { v = r.readBool(name); }
  void operator()(std::string_view name, std::string& v) { v = r.readString(name); }
  void operator()(std::string_view name, Eigen::Vector3d& v) { r.readBlock(name, v.data(), sizeof(double), 3); }
  template <class E>
  void operator()(std::string_view name, E& v, E last) {
    v = r.readEnum(name, last);
  }
  template <StateElement T, class A>
  void operator()(std::string_view name, std::vector<T, A>& v) {
    r.readVector(name, v);
  }
  template <class Column>
  void columns(std::string_view name, std::vector<Column>& cols) {
    const std::string prefix(name);
    const auto count = r.read<std::uint64_t>(prefix + ".columns");
    if (count > kMaxHistoryColumns)
      throw StateError("checkpoint block '" + prefix + ".columns' holds " + std::to_string(count) +
                       " columns: the file is damaged");
    cols.assign(static_cast<std::size_t>(count), {});
    for (std::size_t q = 0; q < cols.size(); ++q) r.readVector(prefix + "." + std::to_string(q), cols[q]);
  }
};

constexpr const char* kAxes[3] = {"x", "y", "z"};

// P is T or const T: one function serves both directions.

template <class IO, class P>
void transferLinearSpring(IO& io, P& p) {
  io("law.stiffness_mode", p.stiffness_mode, LinearSpringParams::StiffnessMode::Constant);
  io("law.modulus", p.modulus);
  io("law.constant_normal_stiffness", p.constant_normal_stiffness);
  io("law.normal_to_shear_ratio", p.normal_to_shear_ratio);
  io("law.friction", p.friction);
  io("law.normal_damping_ratio", p.normal_damping_ratio);
  io("law.shear_damping_ratio", p.shear_damping_ratio);
}

template <class IO, class P>
void transferParams(IO& io, P& p) {
  io("params.skin", p.skin);
  io("params.force_gap_fraction", p.force_gap_fraction);
  io("params.mass_scale", p.mass_scale);
  io("params.local_damping", p.local_damping);
  io("params.gravity", p.gravity);
  io("params.sort_by_cell", p.sort_by_cell);
  io("params.layered_cells", p.layered_cells);
}

template <class IO, class M>
void transferMotion(IO& io, M& m) {
  io("motion.dt", m.dt);
  io("motion.local_damping", m.local_damping);
  io("motion.gravity", m.gravity);
}

template <class IO, class C>
void transferClock(IO& io, C& c) {
  io("clock.time", c.time);
  io("clock.steps", c.steps);
  io("clock.rebuilds", c.rebuilds);
  io("clock.refreshes", c.refreshes);
  io("clock.auto_dt_safety", c.auto_dt_safety);
  io("neighbours.max_displacement2", c.max_displacement2);
  io("neighbours.travel_before_refresh", c.travel_before_refresh);
  io("neighbours.rebuild_requested", c.rebuild_requested);
  io("pairs.forces_current", c.pair_forces_current);
  io("pairs.forces_asked", c.pair_forces_asked);
}

template <class IO, class W>
void transferWall(IO& io, W& w, std::size_t index) {
  const std::string p = "walls[" + std::to_string(index) + "].";
  io(p + "name", w.name);
  io(p + "shape", w.shape, WallShape::Cylinder);
  io(p + "origin", w.origin);
  io(p + "normal", w.normal);
  io(p + "bound", w.bound, PlaneBound::Rectangle);
  io(p + "disc_radius", w.disc_radius);
  io(p + "u_axis", w.u_axis);
  io(p + "v_axis", w.v_axis);
  io(p + "half_u", w.half_u);
  io(p + "half_v", w.half_v);
  io(p + "radius", w.radius);
  io(p + "z_min", w.z_min);
  io(p + "z_max", w.z_max);
  io(p + "stack", w.stack);
  io(p + "stiffness", w.stiffness);
  io(p + "friction", w.friction);
  io(p + "velocity", w.velocity);
  io(p + "radial_velocity", w.radial_velocity);
  io(p + "force", w.force);
  io(p + "moment", w.moment);
  io(p + "normal_force", w.normal_force);
  io(p + "contact_count", w.contact_count);
  io(p + "contact_stiffness_sum", w.contact_stiffness_sum);
  io(p + "travel_since_build", w.travel_since_build);
  io(p + "travel_since_refresh", w.travel_since_refresh);
}

template <class IO, class L>
void transferCandidates(IO& io, L& candidates) {
  io("candidates.second", candidates.second);
  io("candidates.row_start", candidates.row_start);
}

template <class IO, class L>
void transferPairs(IO& io, L& pairs) {
  io("pairs.first", pairs.first);
  io("pairs.second", pairs.second);
  io("pairs.row_start", pairs.row_start);
  io("pairs.partner_start", pairs.partner_start);
  io("pairs.partner_slot", pairs.partner_slot);
  io.columns("pairs.history", pairs.history);
}

template <class IO, class L>
void transferWallCandidates(IO& io, L& candidates) {
  io("wall_candidates.particle", candidates.particle);
  io("wall_candidates.wall", candidates.wall);
}

template <class IO, class L>
void transferWallContacts(IO& io, L& wc) {
  io("wall_contacts.row_start", wc.row_start);
  io("wall_contacts.wall", wc.wall);
  io.columns("wall_contacts.history", wc.history);
  for (int c = 0; c < 3; ++c) io(std::string("wall_contacts.force.") + kAxes[c], wc.force[c]);
  for (int c = 0; c < 3; ++c) io(std::string("wall_contacts.moment.") + kAxes[c], wc.moment[c]);
  io("wall_contacts.stiffness", wc.stiffness);
  io("wall_contacts.normal_force", wc.normal_force);
  io("wall_contacts.least_clearance", wc.least_clearance);
}

template <class IO, class B, class I>
void transferBuildState(IO& io, B& built_at, I& index_at_build) {
  for (int c = 0; c < 3; ++c) io(std::string("neighbours.search_positions.") + kAxes[c], built_at.search[c]);
  for (int c = 0; c < 3; ++c) io(std::string("neighbours.refresh_offset.") + kAxes[c], built_at.refresh_offset[c]);
  io("neighbours.index_at_build", index_at_build);
}

// Block name of real column k of the store, from the schema.
std::string columnName(const FieldSpec& f, int component) {
  std::string name = "particles." + std::string(f.name);
  if (f.components == 3) return name + "." + "xyz"[component];
  if (f.components > 1) return name + "." + std::to_string(component);
  return name;
}

// --- The contact law: one writer and one reader per law type, so a law added
// to the variant without them does not compile.

template <bool kViscous>
void writeLaw(Saver& io, const LinearSpringCoulomb<kViscous>& law) {
  transferLinearSpring(io, law.params());
}

template <bool kViscous>
LinearSpringCoulomb<kViscous> readLaw(Loader& io, std::type_identity<LinearSpringCoulomb<kViscous>>) {
  LinearSpringParams p;
  transferLinearSpring(io, p);
  try {
    return LinearSpringCoulomb<kViscous>(p);
  } catch (const std::invalid_argument& e) {
    throw StateError(std::string("checkpoint contact law cannot be built: ") + e.what());
  }
}

template <std::size_t I = 0>
ContactLaw readLawAlternative(Loader& io, std::uint64_t index) {
  if constexpr (I < std::variant_size_v<ContactLaw>) {
    using Law = std::variant_alternative_t<I, ContactLaw>;
    if (index == I) return ContactLaw(std::in_place_index<I>, readLaw(io, std::type_identity<Law>{}));
    return readLawAlternative<I + 1>(io, index);
  } else {
    throw StateError("checkpoint holds contact law " + std::to_string(index) + "; this build knows " +
                     std::to_string(std::variant_size_v<ContactLaw>) + " laws");
  }
}

// --- Consistency of a loaded state: whatever passes here cannot make a step
// or a rebuild index out of bounds.

[[noreturn]] void inconsistent(const std::string& what) {
  throw StateError("checkpoint engine state is inconsistent: " + what);
}

void checkSize(const std::string& what, std::size_t size, std::size_t expected) {
  if (size != expected)
    inconsistent(what + " has " + std::to_string(size) + " entries, expected " + std::to_string(expected));
}

// CSR offsets of `rows` rows over `entries` entries (empty: a list never built).
void checkOffsets(const std::string& what, std::span<const std::int32_t> start, std::size_t rows, std::size_t entries) {
  if (start.empty() && rows == 0 && entries == 0) return;
  checkSize(what, start.size(), rows + 1);
  if (start.front() != 0 || static_cast<std::size_t>(start.back()) != entries)
    inconsistent(what + " does not run from 0 to " + std::to_string(entries));
  for (std::size_t i = 0; i + 1 < start.size(); ++i)
    if (start[i] > start[i + 1]) inconsistent(what + " decreases at row " + std::to_string(i));
}

void checkRange(const std::string& what, std::span<const std::int32_t> v, std::int64_t lo, std::int64_t hi) {
  for (std::size_t k = 0; k < v.size(); ++k)
    if (v[k] < lo || v[k] >= hi)
      inconsistent(what + "[" + std::to_string(k) + "] = " + std::to_string(v[k]) + " is outside [" +
                   std::to_string(lo) + ", " + std::to_string(hi) + ")");
}

template <class Column>
void checkHistory(const std::string& what, const std::vector<Column>& history, int history_size, std::size_t entries,
                  bool built) {
  const bool never_filled = history.empty() && entries == 0 && !built;
  if (!never_filled) checkSize(what + " columns", history.size(), static_cast<std::size_t>(history_size));
  for (const auto& column : history) checkSize(what, column.size(), entries);
}

std::size_t rowsOf(std::span<const std::int32_t> start) { return start.empty() ? 0 : start.size() - 1; }

// Rows of pairs (i, second[q]) as the lists build them: every second above its
// row's particle, ascending along the row. The fused step relies on it (a
// row's last slot says whether the row reaches a later thread's particles),
// and so does the merge that carries histories at a refresh. Offsets and
// ranges are checked before.
void checkRowsAscend(const std::string& what, std::span<const std::int32_t> start,
                     std::span<const std::int32_t> second) {
  for (std::size_t i = 0; i < rowsOf(start); ++i)
    for (std::int32_t q = start[i]; q < start[i + 1]; ++q) {
      const std::int32_t below = q == start[i] ? static_cast<std::int32_t>(i) : second[static_cast<std::size_t>(q - 1)];
      if (second[static_cast<std::size_t>(q)] <= below)
        inconsistent(what + "[" + std::to_string(q) + "] = " + std::to_string(second[static_cast<std::size_t>(q)]) +
                     " is not above " + (q == start[i] ? "its row's particle " : "the second before it, ") +
                     std::to_string(below));
    }
}

// Wall candidates as buildWallCandidateList lists them: a wall index for each
// particle index, each (particle, wall) above the one before; the particles
// are rows of the wall contact list, which is refreshed from them.
void checkWallCandidates(const WallCandidateList& candidates, std::size_t rows, std::size_t walls) {
  checkSize("wall_candidates.wall", candidates.wall.size(), candidates.particle.size());
  checkRange("wall_candidates.particle", candidates.particle, 0, static_cast<std::int64_t>(rows));
  checkRange("wall_candidates.wall", candidates.wall, 0, static_cast<std::int64_t>(walls));
  for (std::size_t k = 1; k < candidates.size(); ++k) {
    const std::int32_t pi = candidates.particle[k - 1], wi = candidates.wall[k - 1];
    const std::int32_t p = candidates.particle[k], w = candidates.wall[k];
    if (p < pi || (p == pi && w <= wi))
      inconsistent("wall_candidates[" + std::to_string(k) + "] = (" + std::to_string(p) + ", " + std::to_string(w) +
                   ") is not above the one before it, (" + std::to_string(pi) + ", " + std::to_string(wi) + ")");
  }
}

// The force list's two views of one set of slots: slot q lies in row first[q];
// particle j's partner slots are exactly the slots whose second is j,
// ascending. The gather and the handed results (handed_results.h) count on
// both. Offsets and ranges are checked before.
void checkPairViews(const PairList& pairs) {
  for (std::size_t i = 0; i < rowsOf(pairs.row_start); ++i)
    for (std::int32_t q = pairs.row_start[i]; q < pairs.row_start[i + 1]; ++q)
      if (pairs.first[static_cast<std::size_t>(q)] != static_cast<std::int32_t>(i))
        inconsistent("pairs.first[" + std::to_string(q) +
                     "] = " + std::to_string(pairs.first[static_cast<std::size_t>(q)]) +
                     " is not the particle of its row, " + std::to_string(i));
  checkRowsAscend("pairs.second", pairs.row_start, pairs.second);
  // Each entry names a slot of its own particle, ascending: no slot twice, and
  // as many entries as slots (the offsets), so every slot once.
  for (std::size_t j = 0; j < rowsOf(pairs.partner_start); ++j)
    for (std::int32_t e = pairs.partner_start[j]; e < pairs.partner_start[j + 1]; ++e) {
      const std::int32_t k = pairs.partner_slot[static_cast<std::size_t>(e)];
      const auto entry = [&] { return "pairs.partner_slot[" + std::to_string(e) + "] = " + std::to_string(k); };
      if (pairs.second[static_cast<std::size_t>(k)] != static_cast<std::int32_t>(j))
        inconsistent(entry() + " is a slot of particle " + std::to_string(pairs.second[static_cast<std::size_t>(k)]) +
                     ", not of " + std::to_string(j));
      if (e > pairs.partner_start[j] && k <= pairs.partner_slot[static_cast<std::size_t>(e - 1)])
        inconsistent(entry() + " does not ascend for particle " + std::to_string(j));
    }
}

void checkParams(const SystemParams& p) {
  if (!(p.skin > 0.0) || !(p.force_gap_fraction > 0.0 && p.force_gap_fraction <= 1.0) || !(p.mass_scale >= 1.0) ||
      !(p.local_damping >= 0.0 && p.local_damping < 1.0))
    inconsistent("system parameters out of range");
}

void checkParticles(ParticleStore& p) {
  const std::size_t n = p.rawIds().size();
  checkSize("particles.flags", p.rawFlags().size(), n);
  const std::int64_t next = p.nextId();
  for (std::size_t i = 0; i < n; ++i)
    if (p.rawIds()[i] < 0 || p.rawIds()[i] >= next)
      inconsistent("particle id " + std::to_string(p.rawIds()[i]) + " is not below the next id " +
                   std::to_string(next));
}

}  // namespace

std::uint32_t systemStateVersion() { return kSystemStateVersion; }

void saveSystemState(const System& s, StateWriter& out) {
  Saver io{out};
  out.write("system.version", kSystemStateVersion);

  out.write("law.variant", static_cast<std::uint64_t>(s.law_.index()));
  std::visit([&](const auto& law) { writeLaw(io, law); }, s.law_);
  transferParams(io, s.params_);
  transferMotion(io, s.motion_);
  const Clock clock{s.time_,
                    s.steps_,
                    s.rebuilds_,
                    s.refreshes_,
                    s.auto_dt_safety_,
                    s.max_displacement2_,
                    s.travel_before_refresh_,
                    s.rebuild_requested_,
                    s.pair_forces_current_,
                    s.pair_forces_asked_};
  transferClock(io, clock);

  out.write("walls.count", static_cast<std::uint64_t>(s.walls_.size()));
  for (std::size_t i = 0; i < s.walls_.size(); ++i) transferWall(io, s.walls_[i], i);

  const ParticleStore& p = s.particles_;
  const std::size_t n = p.size();
  for (const FieldSpec& f : kParticleFields) {
    if (f.field == ParticleField::Flags) {
      out.writeBlock("particles.flags", p.flags(), sizeof(std::uint32_t), n);
    } else if (f.field == ParticleField::Id) {
      const std::vector<std::int64_t> ids(p.ids(), p.ids() + n);  // 64 bits in the file
      out.writeBlock("particles.id", ids.data(), sizeof(std::int64_t), n);
    } else {
      for (int c = 0; c < f.components; ++c)
        out.writeBlock(columnName(f, c), p.copyColumn(f.field, c).data(), sizeof(double), n);
    }
  }
  out.write("particles.next_id", p.nextId());

  transferCandidates(io, s.candidates_);
  transferPairs(io, s.pairs_);
  // After a step that kept its pair forces in rings the list holds older
  // results, of rows that depend on the threads' split: zeros instead, so that
  // the file is the same on any number of threads.
  if (s.pair_forces_current_) {
    io("pairs.result", s.pairs_.result);
  } else {
    io("pairs.result", std::vector<PairResult>(s.pairs_.result.size()));
  }
  transferWallCandidates(io, s.wall_candidates_);
  transferWallContacts(io, s.wall_contacts_);
  transferBuildState(io, s.built_at_, s.index_at_build_);
}

void loadSystemState(System& s, StateReader& in) {
  Loader io{in};
  const auto version = in.read<std::uint32_t>("system.version");
  if (version != kSystemStateVersion)
    throw StateError("checkpoint engine state version " + std::to_string(version) +
                     " is not supported (this build reads " + std::to_string(kSystemStateVersion) + ")");

  // Everything is staged and checked first, so a failure leaves s as it was.
  ContactLaw law = readLawAlternative(io, in.read<std::uint64_t>("law.variant"));
  SystemParams params;
  transferParams(io, params);
  checkParams(params);
  MotionParams motion;
  transferMotion(io, motion);
  // The step reads the motion's copies, the measurements the parameters';
  // the setters keep them equal.
  if (!(motion.gravity == params.gravity) || !(motion.local_damping == params.local_damping))
    inconsistent("motion.gravity and motion.local_damping differ from params.gravity and params.local_damping");
  Clock clock;
  transferClock(io, clock);

  const auto wall_count = in.read<std::uint64_t>("walls.count");
  if (wall_count != s.walls_.size())
    throw StateError("checkpoint holds " + std::to_string(wall_count) + " walls, this system has " +
                     std::to_string(s.walls_.size()) + ": build it with the same walls before loading");
  std::vector<Wall> walls(s.walls_.size());
  for (std::size_t i = 0; i < walls.size(); ++i) transferWall(io, walls[i], i);

  // The real columns are read first and placed into the store's records once
  // their lengths are known to match the ids'.
  ParticleStore particles;
  struct ReadColumn {
    const FieldSpec* field;
    int component;
    std::vector<double> values;
  };
  std::vector<ReadColumn> columns;
  for (const FieldSpec& f : kParticleFields) {
    if (f.field == ParticleField::Flags) {
      in.readVector("particles.flags", particles.rawFlags());
    } else if (f.field == ParticleField::Id) {
      std::vector<std::int64_t> ids;  // 64 bits in the file, below 2^31 in memory
      in.readVector("particles.id", ids);
      for (const std::int64_t id : ids)
        if (id < 0 || id > std::numeric_limits<std::int32_t>::max())
          throw StateError("particle id " + std::to_string(id) + " is not in [0, 2^31)");
      particles.rawIds().assign(ids.begin(), ids.end());
    } else {
      for (int c = 0; c < f.components; ++c) {
        columns.push_back({&f, c, {}});
        in.readVector(columnName(f, c), columns.back().values);
      }
    }
  }
  particles.setNextId(in.read<std::int64_t>("particles.next_id"));
  const std::size_t particle_count = particles.rawIds().size();
  for (const ReadColumn& c : columns) checkSize(columnName(*c.field, c.component), c.values.size(), particle_count);
  checkSize("particles.flags", particles.rawFlags().size(), particle_count);
  particles.resize(particle_count);
  for (const ReadColumn& c : columns) particles.assignColumn(c.field->field, c.component, c.values);

  CandidateList candidates;
  transferCandidates(io, candidates);
  PairList pairs;
  transferPairs(io, pairs);
  io("pairs.result", pairs.result);
  WallCandidateList wall_candidates;
  transferWallCandidates(io, wall_candidates);
  WallContactList contacts;
  transferWallContacts(io, contacts);
  BuildPositions built_at;
  AlignedVector<std::int32_t> index_at_build;
  transferBuildState(io, built_at, index_at_build);

  // Consistency. Lists not rebuilt since particles changed describe the
  // particles of the last build, whose count is their row count.
  checkParticles(particles);
  // Displacement bounds: a NaN or a negative value would switch off the
  // neighbour lists' staleness test and let contacts go unseen.
  if (!(clock.max_displacement2 >= 0.0 && std::isfinite(clock.max_displacement2)) ||
      !(clock.travel_before_refresh >= 0.0 && std::isfinite(clock.travel_before_refresh)))
    inconsistent("neighbour displacement bounds are negative or not finite");
  for (const Wall& w : walls)
    if (!(w.travel_since_build >= 0.0 && std::isfinite(w.travel_since_build)) ||
        !(w.travel_since_refresh >= 0.0 && std::isfinite(w.travel_since_refresh)))
      inconsistent("wall '" + w.name + "': its travel since the last build or refresh is negative or not finite");
  const std::size_t n = particles.size();
  const int h = historySize(law);
  const bool current = !clock.rebuild_requested;

  const std::size_t candidate_count = candidates.second.size();
  const std::size_t candidate_rows = rowsOf(candidates.row_start);
  checkOffsets("candidates.row_start", candidates.row_start, candidate_rows, candidate_count);
  checkRange("candidates.second", candidates.second, 0, static_cast<std::int64_t>(candidate_rows));
  checkRowsAscend("candidates.second", candidates.row_start, candidates.second);

  const std::size_t slots = pairs.first.size();
  const std::size_t pair_rows = rowsOf(pairs.row_start);
  checkSize("pairs.second", pairs.second.size(), slots);
  checkOffsets("pairs.row_start", pairs.row_start, pair_rows, slots);
  checkOffsets("pairs.partner_start", pairs.partner_start, pair_rows, slots);
  checkRange("pairs.first", pairs.first, 0, static_cast<std::int64_t>(pair_rows));
  checkRange("pairs.second", pairs.second, 0, static_cast<std::int64_t>(pair_rows));
  checkSize("pairs.partner_slot", pairs.partner_slot.size(), slots);
  checkRange("pairs.partner_slot", pairs.partner_slot, 0, static_cast<std::int64_t>(slots));
  checkSize("pairs.result", pairs.result.size(), slots);
  checkPairViews(pairs);
  checkHistory("pairs.history", pairs.history, h, slots, current);

  const std::size_t entries = contacts.wall.size();
  const std::size_t contact_rows = rowsOf(contacts.row_start);
  checkOffsets("wall_contacts.row_start", contacts.row_start, contact_rows, entries);
  checkRange("wall_contacts.wall", contacts.wall, 0, static_cast<std::int64_t>(walls.size()));
  for (int c = 0; c < 3; ++c) {
    checkSize("wall_contacts.force", contacts.force[c].size(), entries);
    checkSize("wall_contacts.moment", contacts.moment[c].size(), entries);
  }
  checkSize("wall_contacts.stiffness", contacts.stiffness.size(), entries);
  checkSize("wall_contacts.normal_force", contacts.normal_force.size(), entries);
  checkHistory("wall_contacts.history", contacts.history, h, entries, current);
  checkWallCandidates(wall_candidates, contact_rows, walls.size());
  // Empty: a list never built. A NaN or a negative clearance would hide a wall's candidates.
  if (!contacts.least_clearance.empty() || current)
    checkSize("wall_contacts.least_clearance", contacts.least_clearance.size(), walls.size());
  for (const double c : contacts.least_clearance)
    if (!(c >= 0.0)) inconsistent("wall_contacts.least_clearance holds a value that is negative or not a number");

  // Empty: every particle is where it was at the last build.
  if (!index_at_build.empty()) checkSize("neighbours.index_at_build", index_at_build.size(), n);
  // A rebuild looks each particle's old index up in the old lists (an empty
  // list is not consulted).
  std::int64_t old_rows = std::numeric_limits<std::int32_t>::max();
  if (slots > 0) old_rows = std::min<std::int64_t>(old_rows, static_cast<std::int64_t>(pair_rows));
  if (entries > 0) old_rows = std::min<std::int64_t>(old_rows, static_cast<std::int64_t>(contact_rows));
  checkRange("neighbours.index_at_build", index_at_build, -1, old_rows);
  if (index_at_build.empty() && static_cast<std::int64_t>(n) > old_rows)
    inconsistent(
        "neighbours.index_at_build is empty (no particle moved in the lists) but there are more particles than rows");
  if (current) {
    // The next step may use the lists as they are.
    checkSize("candidates.row_start rows", candidate_rows, n);
    checkSize("pairs.row_start rows", pair_rows, n);
    checkSize("wall_contacts.row_start rows", contact_rows, n);
    for (int c = 0; c < 3; ++c) {
      checkSize("neighbours.search_positions", built_at.search[c].size(), n);
      checkSize("neighbours.refresh_offset", built_at.refresh_offset[c].size(), n);
      // Each offset component is at most the travel saved with it (and over by
      // its single-precision rounding, 2^-24); a larger one would hide part of
      // a displacement from the staleness test, and a NaN all of it.
      const double offset_bound = clock.travel_before_refresh * (1.0 + 0x1p-22);
      for (const float offset : built_at.refresh_offset[c])
        if (!(std::abs(offset) <= offset_bound))
          inconsistent(
              "neighbours.refresh_offset holds a value that is not finite or exceeds the travel since the cell "
              "search (neighbours.travel_before_refresh)");
      for (const double x : built_at.search[c])
        if (!std::isfinite(x)) inconsistent("neighbours.search_positions holds a value that is not finite");
    }
  }

  // Commit: moves only, nothing below throws.
  s.law_ = std::move(law);
  s.params_ = params;
  s.motion_ = motion;
  s.particles_ = std::move(particles);
  s.walls_ = std::move(walls);
  s.candidates_ = std::move(candidates);
  s.pairs_ = std::move(pairs);
  s.wall_candidates_ = std::move(wall_candidates);
  s.wall_contacts_ = std::move(contacts);
  s.built_at_ = std::move(built_at);
  s.index_at_build_ = std::move(index_at_build);
  s.time_ = clock.time;
  s.steps_ = clock.steps;
  s.rebuilds_ = clock.rebuilds;
  s.refreshes_ = clock.refreshes;
  s.auto_dt_safety_ = clock.auto_dt_safety;
  s.max_displacement2_ = clock.max_displacement2;
  s.displacement_known_ = System::DisplacementKnown::Loaded;
  s.step_travel_ = std::numeric_limits<double>::infinity();
  s.travel_before_refresh_ = clock.travel_before_refresh;
  s.rebuild_requested_ = clock.rebuild_requested;
  s.pair_forces_current_ = clock.pair_forces_current;
  s.pair_forces_asked_ = clock.pair_forces_asked;
}

}  // namespace dem
