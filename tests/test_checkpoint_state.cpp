// Checkpoints: a run resumed from a saved engine state is bitwise the run that
// never stopped; damaged, truncated or mismatched checkpoints are refused with
// a StateError that says why.
#include <gtest/gtest.h>
#include <omp.h>

#include <bit>
#include <cstring>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "measurements.h"
#include "state_stream.h"
#include "system_state.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

// --- Streams

std::string saveToString(const System& s) {
  std::ostringstream out;
  StateWriter w(out);
  saveSystemState(s, w);
  w.finish();
  return out.str();
}

void loadFromString(System& s, const std::string& bytes, bool tell_size = true) {
  std::istringstream in(bytes);
  StateReader r(in, tell_size ? std::optional<std::uint64_t>(bytes.size()) : std::nullopt);
  loadSystemState(s, r);
  r.finish();
}

// Runs f and returns the StateError's message ("" when none was thrown).
std::string stateErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const StateError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_STATE_ERROR(statement, text)                                               \
  do {                                                                                    \
    const std::string message_ = stateErrorOf([&] { statement; });                        \
    EXPECT_NE(message_.find(text), std::string::npos) << "message: '" << message_ << "'"; \
  } while (0)

// Offset of the first element of block `name` in a checkpoint (see the layout
// in state_stream.h: u32 name length, name, u64 element size, u64 count).
std::size_t elementsOf(const std::string& bytes, std::string_view name) {
  std::string marker(4, '\0');
  const std::uint32_t length = static_cast<std::uint32_t>(name.size());
  std::memcpy(marker.data(), &length, 4);
  marker += name;
  const std::size_t at = bytes.find(marker);
  if (at == std::string::npos) throw std::runtime_error("no block " + std::string(name));
  return at + marker.size() + 16;
}

// Rewrites the trailing checksum so that a deliberate edit passes it.
void resealChecksum(std::string& bytes) {
  const std::uint64_t sum = fnv1a64(bytes.data(), bytes.size() - 8);
  std::memcpy(bytes.data() + bytes.size() - 8, &sum, 8);
}

// --- Systems

constexpr int kPerSide = 10;
constexpr double kRadius = 1e-4, kSqueeze = 0.002;  // m, -

// A box of six walls with a lid that descends and shears and a side wall that
// retreats, around about 1000 frictional spheres (or none: a system ready for
// a load), with local damping and every third rotation locked.
System buildBox(const LinearSpringParams& law, bool with_particles = true) {
  System s = makeSystem(law, 2e-5, 0.7);
  if (with_particles) addSqueezedLattice(s, kPerSide, kRadius, kSqueeze, 0.002, 0.5, 99);
  addBoxWalls(s, latticeSide(kPerSide, kRadius, kSqueeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -2.0);  // m/s
  s.walls()[1].velocity = Eigen::Vector3d(0.5, 0.0, 0.0);
  for (std::size_t i = 0; i < s.particles().size(); i += 3) s.particles().flags()[i] |= flag::kRotationLocked;
  return s;
}

// 27 spheres in the same kind of box: small checkpoints for byte-by-byte sweeps.
System buildSmallBox() {
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  addSqueezedLattice(s, 3, kRadius, kSqueeze, 0.002, 0.5, 5);
  addBoxWalls(s, latticeSide(3, kRadius, kSqueeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.0, 0.0, -1.0);
  s.setTimeStep(1e-8);
  s.run(50);
  return s;
}

std::size_t loadedSlots(const System& s) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < s.pairs().size(); ++k) n += s.pairs().carriesForce(k);
  return n;
}

// Everything compared between a resumed run and the uninterrupted one.
struct Snapshot {
  std::vector<std::vector<double>> columns;  // every real particle column
  std::vector<std::uint32_t> flags;
  std::vector<std::int64_t> ids;
  std::vector<double> walls;  // per wall: origin, radius, force, moment, normal force, stiffness sum, travels
  std::vector<int> wall_contact_counts;
  std::vector<std::int32_t> first, second, contact_walls, candidate_particles, candidate_walls;
  std::vector<std::vector<double>> pair_history, wall_history;
  // What the last step wrote per contact: measurements read it before the next step.
  std::vector<PairResult> pair_results;
  std::vector<double> wall_contact_results, least_clearance;
  std::vector<double> clock;  // time, dt
  std::uint64_t steps = 0, rebuilds = 0;
};

Snapshot snapshot(const System& s) {
  Snapshot snap;
  const ParticleStore& p = s.particles();
  const std::size_t n = p.size();
  for (const FieldSpec& f : kParticleFields)
    if (f.type == FieldType::Float64)
      for (int c = 0; c < f.components; ++c) snap.columns.push_back(p.copyColumn(f.field, c));
  snap.flags.assign(p.flags(), p.flags() + n);
  snap.ids.assign(p.ids(), p.ids() + n);
  for (const Wall& w : s.walls()) {
    for (const Eigen::Vector3d& v : {w.origin, w.force, w.moment})
      snap.walls.insert(snap.walls.end(), v.begin(), v.end());
    snap.walls.insert(snap.walls.end(), {w.radius, w.normal_force, w.contact_stiffness_sum, w.travel_since_build,
                                         w.travel_since_refresh});
    snap.wall_contact_counts.push_back(w.contact_count);
  }
  snap.first.assign(s.pairs().first.begin(), s.pairs().first.end());
  snap.second.assign(s.pairs().second.begin(), s.pairs().second.end());
  for (const auto& h : s.pairs().history) snap.pair_history.emplace_back(h.begin(), h.end());
  for (const auto& h : s.wallContacts().history) snap.wall_history.emplace_back(h.begin(), h.end());
  snap.pair_results.assign(s.pairs().result.begin(), s.pairs().result.end());
  const WallContactList& wc = s.wallContacts();
  snap.contact_walls.assign(wc.wall.begin(), wc.wall.end());
  snap.candidate_particles.assign(s.wallCandidates().particle.begin(), s.wallCandidates().particle.end());
  snap.candidate_walls.assign(s.wallCandidates().wall.begin(), s.wallCandidates().wall.end());
  snap.least_clearance.assign(wc.least_clearance.begin(), wc.least_clearance.end());
  for (const auto* column : {&wc.force[0], &wc.force[1], &wc.force[2], &wc.moment[0], &wc.moment[1], &wc.moment[2],
                             &wc.stiffness, &wc.normal_force})
    snap.wall_contact_results.insert(snap.wall_contact_results.end(), column->begin(), column->end());
  snap.clock = {s.time(), s.timeStep()};
  snap.steps = s.stepCount();
  snap.rebuilds = s.rebuildCount();
  return snap;
}

template <class T>
bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

template <class T>
bool sameBits(const std::vector<std::vector<T>>& a, const std::vector<std::vector<T>>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!sameBits(a[k], b[k])) return false;
  return true;
}

void expectSameBits(const Snapshot& a, const Snapshot& b) {
  EXPECT_TRUE(sameBits(a.columns, b.columns)) << "particle columns";
  EXPECT_TRUE(sameBits(a.flags, b.flags)) << "flags";
  EXPECT_TRUE(sameBits(a.ids, b.ids)) << "ids";
  EXPECT_TRUE(sameBits(a.walls, b.walls)) << "wall positions and forces";
  EXPECT_EQ(a.wall_contact_counts, b.wall_contact_counts);
  EXPECT_TRUE(sameBits(a.first, b.first) && sameBits(a.second, b.second)) << "pair list";
  EXPECT_TRUE(sameBits(a.pair_history, b.pair_history)) << "pair histories";
  EXPECT_TRUE(sameBits(a.wall_history, b.wall_history)) << "wall contact histories";
  EXPECT_TRUE(sameBits(a.contact_walls, b.contact_walls)) << "wall contact list";
  EXPECT_TRUE(sameBits(a.candidate_particles, b.candidate_particles) && sameBits(a.candidate_walls, b.candidate_walls))
      << "wall candidates";
  EXPECT_TRUE(sameBits(a.least_clearance, b.least_clearance)) << "walls' least clearances";
  EXPECT_TRUE(sameBits(a.pair_results, b.pair_results)) << "per-slot pair results";
  EXPECT_TRUE(sameBits(a.wall_contact_results, b.wall_contact_results)) << "per-contact wall results";
  EXPECT_TRUE(sameBits(a.clock, b.clock)) << "time and time step";
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.rebuilds, b.rebuilds);
}

bool anyDifference(const Snapshot& a, const Snapshot& b) {
  return !sameBits(a.columns, b.columns) || !sameBits(a.walls, b.walls) || !sameBits(a.pair_history, b.pair_history);
}

// Runs the packing to `steps`, checking that the last few steps built no
// neighbour list: the save falls between rebuilds, with skin partly used.
void runToMidInterval(System& s, std::uint64_t steps) {
  s.run(steps - 20);
  const std::uint64_t rebuilds = s.rebuildCount();
  s.run(20);
  ASSERT_EQ(s.rebuildCount(), rebuilds) << "the save should fall between rebuilds, not right after one";
  ASSERT_GT(s.walls()[5].travel_since_build, 0.0);
  ASSERT_GT(s.rebuildCount(), 1u);
}

constexpr std::uint64_t kBefore = 700;  // steps before the save
constexpr std::uint64_t kAfter = 500;   // steps after it: at least one rebuild

class ThreadCount {
 public:
  explicit ThreadCount(int n) : saved_(omp_get_max_threads()) { omp_set_num_threads(n); }
  ~ThreadCount() { omp_set_num_threads(saved_); }

 private:
  int saved_;
};

}  // namespace

// --- The stream format

TEST(StateStream, EveryHelperRoundTripsBitForBit) {
  struct Record {
    double a;
    std::int32_t b;
  };
  enum class Colour { Red, Green, Blue };
  const double nan_with_payload = std::bit_cast<double>(0x7ff80000deadbeefull);
  const std::vector<std::int32_t> ints = {3, -1, 7};
  AlignedVector<double> reals = {1.5, -0.0, nan_with_payload};
  const std::vector<Record> records = {{1.0, 2}, {3.0, 4}};
  const std::string text("a\0b c", 5);

  std::stringstream io;
  StateWriter w(io);
  w.write("scalar", nan_with_payload);
  w.write("count", std::uint64_t{1} << 40);
  w.writeBool("flag", true);
  w.writeEnum("colour", Colour::Blue);
  w.writeString("text", text);
  w.writeString("empty text", "");
  w.writeVector("ints", ints);
  w.writeVector("reals", reals);
  w.writeVector("records", records);
  w.writeVector("none", std::vector<double>{});
  w.finish();

  for (bool tell_size : {true, false}) {
    std::istringstream in(io.str());
    StateReader r(in, tell_size ? StateReader::remainingBytes(in) : std::nullopt);
    EXPECT_EQ(r.formatVersion(), kStateFormatVersion);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(r.read<double>("scalar")), 0x7ff80000deadbeefull);
    EXPECT_EQ(r.read<std::uint64_t>("count"), std::uint64_t{1} << 40);
    EXPECT_TRUE(r.readBool("flag"));
    EXPECT_EQ(r.readEnum("colour", Colour::Blue), Colour::Blue);
    EXPECT_EQ(r.readString("text"), text);
    EXPECT_EQ(r.readString("empty text"), "");
    std::vector<std::int32_t> ints_back = {9, 9, 9, 9, 9};
    r.readVector("ints", ints_back);
    EXPECT_EQ(ints_back, ints);
    AlignedVector<double> reals_back;
    r.readVector("reals", reals_back);
    ASSERT_EQ(reals_back.size(), reals.size());
    EXPECT_EQ(std::memcmp(reals_back.data(), reals.data(), reals.size() * sizeof(double)), 0);
    std::vector<Record> records_back;
    r.readVector("records", records_back);
    ASSERT_EQ(records_back.size(), 2u);
    EXPECT_EQ(records_back[1].a, 3.0);
    EXPECT_EQ(records_back[1].b, 4);
    std::vector<double> none = {1.0};
    r.readVector("none", none);
    EXPECT_TRUE(none.empty());
    EXPECT_NO_THROW(r.finish());
    EXPECT_EQ(r.bytesRead(), io.str().size());
  }
  EXPECT_EQ(StateReader::remainingBytes(io), io.str().size());
}

TEST(StateStream, ReaderChecksNamesElementSizesCountsAndValues) {
  std::stringstream io;
  StateWriter w(io);
  w.write("walls", std::uint64_t{6});
  w.write("eight bytes", 1.0);
  w.writeVector("three", std::vector<double>{1, 2, 3});
  w.write("not a bool", std::uint8_t{2});
  w.write("colour", std::int64_t{3});
  w.finish();
  const std::string bytes = io.str();

  auto reader = [&](std::istringstream& in) { return StateReader(in, bytes.size()); };
  {
    std::istringstream in(bytes);
    StateReader r = reader(in);
    EXPECT_EQ(stateErrorOf([&] { r.read<std::uint64_t>("pairs.first"); }),
              "checkpoint block 'pairs.first' expected, found 'walls'");
  }
  {
    std::istringstream in(bytes);
    StateReader r = reader(in);
    r.read<std::uint64_t>("walls");
    EXPECT_STATE_ERROR(r.read<float>("eight bytes"), "has elements of 8 bytes, expected 4");
  }
  {
    std::istringstream in(bytes);
    StateReader r = reader(in);
    r.read<std::uint64_t>("walls");
    r.read<double>("eight bytes");
    double two[2];
    EXPECT_STATE_ERROR(r.readBlock("three", two, sizeof(double), 2), "holds 3 elements, expected 2");
  }
  {
    std::istringstream in(bytes);
    StateReader r = reader(in);
    r.read<std::uint64_t>("walls");
    r.read<double>("eight bytes");
    std::vector<double> three;
    r.readVector("three", three);
    EXPECT_STATE_ERROR(r.readBool("not a bool"), "not a bool");
    enum class Colour { Red, Green, Blue };
    EXPECT_STATE_ERROR(r.readEnum("colour", Colour::Blue), "out of range");
  }
  {
    // Blocks left unread show as such, not as damage.
    std::istringstream in(bytes);
    StateReader r = reader(in);
    r.read<std::uint64_t>("walls");
    EXPECT_EQ(stateErrorOf([&] { r.finish(); }), "checkpoint block 'checksum' expected, found 'eight bytes'");
  }
  EXPECT_THROW(w.write("late", 1.0), std::logic_error);
  EXPECT_THROW(StateWriter(io).write("checksum", 1.0), std::invalid_argument);
}

TEST(StateStream, RefusesOtherStreamsAndOtherVersions) {
  std::istringstream text("a text file, long enough to hold a header");
  EXPECT_STATE_ERROR(StateReader{text}, "not a checkpoint");
  std::istringstream empty("");
  EXPECT_STATE_ERROR(StateReader{empty}, "checkpoint is truncated");

  std::stringstream io;
  StateWriter(io).finish();
  std::string bytes = io.str();
  const std::uint32_t other_version = kStateFormatVersion + 1;
  std::memcpy(bytes.data() + 8, &other_version, 4);
  std::istringstream in(bytes);
  EXPECT_STATE_ERROR(StateReader{in}, "format version 2 is not supported");
}

TEST(StateStream, DamagedCountIsRefusedWithoutAllocatingIt) {
  std::stringstream io;
  StateWriter w(io);
  w.writeVector("column", std::vector<double>(1000, 1.0));
  w.finish();
  std::string bytes = io.str();
  const std::uint64_t huge = std::uint64_t{1} << 58;  // 2 EiB of doubles
  std::memcpy(bytes.data() + elementsOf(bytes, "column") - 8, &huge, 8);
  for (bool tell_size : {true, false}) {
    // Without the size the reader grows in chunks, so it meets the end of the
    // stream long before it could ask for the whole count (ASan would abort).
    std::istringstream in(bytes);
    StateReader r(in, tell_size ? std::optional<std::uint64_t>(bytes.size()) : std::nullopt);
    std::vector<double> column;
    EXPECT_STATE_ERROR(r.readVector("column", column), "checkpoint is truncated");
    EXPECT_LE(column.capacity() * sizeof(double), std::size_t{1} << 20) << "at most one chunk of a megabyte";
  }
}

TEST(StateStream, ChecksumCatchesAFlippedByteAndTrailingBytesAreRefused) {
  std::stringstream io;
  StateWriter w(io);
  w.writeVector("column", std::vector<double>(100, 1.0));
  w.finish();
  std::string bytes = io.str();
  bytes[elementsOf(bytes, "column") + 17] ^= 0x10;
  {
    std::istringstream in(bytes);
    StateReader r(in, bytes.size());
    std::vector<double> column;
    r.readVector("column", column);  // the damage is inside the elements
    EXPECT_EQ(stateErrorOf([&] { r.finish(); }), "checkpoint checksum does not match: the file is damaged");
  }
  const std::string longer = io.str() + "x";
  std::istringstream in(longer);
  StateReader r(in, longer.size());
  std::vector<double> column;
  r.readVector("column", column);
  EXPECT_STATE_ERROR(r.finish(), "1 bytes after its checksum");
}

// --- The engine state

// The uninterrupted run and the one saved in mid-interval, loaded into a fresh
// system (walls only: particles come from the checkpoint) and resumed.
TEST(CheckpointState, ResumedRunIsBitwiseTheUninterruptedOne) {
  System original = buildBox(sandLaw());
  original.setTimeStep(1e-8);
  runToMidInterval(original, kBefore);
  ASSERT_GT(loadedSlots(original), 2000u) << "the packing should be busy with contacts";

  std::stringstream saved;
  StateWriter writer(saved);
  saveSystemState(original, writer);
  writer.finish();
  const Snapshot at_save = snapshot(original);
  const std::uint64_t rebuilds_at_save = original.rebuildCount();
  original.run(kAfter);
  ASSERT_GT(original.rebuildCount(), rebuilds_at_save) << "the resumed part should cross a neighbour rebuild";

  System resumed = buildBox(sandLaw(), false);
  StateReader reader(saved, StateReader::remainingBytes(saved));
  loadSystemState(resumed, reader);
  reader.finish();
  expectSameBits(snapshot(resumed), at_save);
  EXPECT_TRUE(resumed.neighboursCurrent());
  resumed.run(kAfter);
  expectSameBits(snapshot(resumed), snapshot(original));
}

// The control: the same restart without the contact histories does not give
// the same bits, so the comparison above can fail.
TEST(CheckpointState, ResumingWithoutTheHistoriesDiverges) {
  System original = buildBox(sandLaw());
  original.setTimeStep(1e-8);
  runToMidInterval(original, kBefore);
  const std::string saved = saveToString(original);
  original.run(100);

  System resumed = buildBox(sandLaw(), false);
  loadFromString(resumed, saved);
  for (auto& column : resumed.mutablePairs().history) std::fill(column.begin(), column.end(), 0.0);
  resumed.run(100);
  EXPECT_TRUE(anyDifference(snapshot(resumed), snapshot(original)));
}

// Deletions before the save (one long past, one still pending, so the lists
// describe the particles of the last build), with dashpots, an automatic time
// step and parameters changed after construction; loaded into a system that
// has run on its own, so nothing it held may leak into the resumed run.
TEST(CheckpointState, ResumedRunAfterDeletionsIsBitwiseTheUninterruptedOne) {
  LinearSpringParams viscous = sandLaw();
  viscous.normal_damping_ratio = 0.05;
  viscous.shear_damping_ratio = 0.02;
  System original = buildBox(viscous);
  original.setGravity(Eigen::Vector3d(0.0, 0.0, -9.81));
  original.setMassScale(4.0);
  original.useAutomaticTimeStep(0.3);
  runToMidInterval(original, 300);

  auto doomed = [&](std::size_t stride, std::size_t offset) {
    std::vector<std::int64_t> ids;
    for (std::size_t i = offset; i < original.particles().size(); i += stride)
      ids.push_back(original.particles().ids()[i]);
    return ids;
  };
  original.removeParticles(doomed(41, 3));
  original.run(137);
  // The particle with the highest id goes too: only the saved next id keeps it from being issued again.
  std::int64_t highest = 0;
  for (std::size_t i = 0; i < original.particles().size(); ++i)
    highest = std::max<std::int64_t>(highest, original.particles().ids()[i]);
  std::vector<std::int64_t> second = doomed(53, 7);
  second.push_back(highest);
  original.removeParticles(second);
  ASSERT_FALSE(original.neighboursCurrent());
  const std::size_t survivors = original.particles().size();

  const std::string saved = saveToString(original);
  const std::uint64_t rebuilds_at_save = original.rebuildCount();
  original.run(kAfter);
  ASSERT_GT(original.rebuildCount(), rebuilds_at_save + 1) << "the pending rebuild and at least one more";

  System resumed = buildBox(viscous);
  resumed.setTimeStep(5e-9);
  resumed.run(30);
  loadFromString(resumed, saved);
  EXPECT_EQ(resumed.particles().size(), survivors);
  EXPECT_EQ(resumed.law().index(), original.law().index());
  EXPECT_EQ(resumed.params().mass_scale, 4.0);
  resumed.run(kAfter);
  expectSameBits(snapshot(resumed), snapshot(original));
  // An automatic step follows a new mass scale; a fixed one would stay.
  const double dt_before = original.timeStep();
  original.setMassScale(9.0);
  resumed.setMassScale(9.0);
  ASSERT_NE(original.timeStep(), dt_before);
  EXPECT_EQ(resumed.timeStep(), original.timeStep());

  NewParticle extra;
  extra.radius = kRadius;
  extra.density = kDensity;
  original.addParticle(extra);
  resumed.addParticle(extra);
  EXPECT_EQ(resumed.particles().ids()[survivors], highest + 1);
  EXPECT_EQ(resumed.particles().ids()[survivors], original.particles().ids()[survivors]);
}

// Saved one step before particle motion (not a wall: they stand still) uses up
// half the skin: the resumed run must rebuild at its first step, as the
// uninterrupted one does. The spheres start a little apart, so they travel
// and collide rather than rattle in place.
TEST(CheckpointState, SaveJustBeforeADisplacementRebuildResumesIntoIt) {
  constexpr double kSkin = 2e-6, kGap = -0.005;  // m, - (a negative squeeze)
  auto build = [&](bool with_particles) {
    System s = makeSystem(sandLaw(), kSkin, 0.0);
    if (with_particles) addSqueezedLattice(s, kPerSide, kRadius, kGap, 0.002, 0.5, 99);
    addBoxWalls(s, latticeSide(kPerSide, kRadius, kGap), 1e6, 0.475);
    return s;
  };
  System probe = build(true);
  probe.setTimeStep(1e-8);
  probe.run(1);
  const std::uint64_t initial = probe.rebuildCount();
  while (probe.rebuildCount() == initial && probe.stepCount() < 5000) probe.step();
  ASSERT_GT(probe.rebuildCount(), initial) << "particles should use up half the skin";
  ASSERT_GT(probe.stepCount(), 20u);

  System original = build(true);
  original.setTimeStep(1e-8);
  original.run(probe.stepCount() - 1);
  ASSERT_EQ(original.rebuildCount(), initial);
  const std::string saved = saveToString(original);
  original.run(300);
  ASSERT_GT(loadedSlots(original), 100u) << "the spheres should have met";

  System resumed = build(false);
  loadFromString(resumed, saved);
  resumed.step();
  EXPECT_EQ(resumed.rebuildCount(), initial + 1);
  resumed.run(299);
  expectSameBits(snapshot(resumed), snapshot(original));
}

TEST(CheckpointState, SavedOnOneThreadResumedOnTwoIsTheOneThreadRun) {
  auto build = [] {
    System s = buildBox(sandLaw());
    s.setTimeStep(1e-8);
    return s;
  };
  Snapshot uninterrupted;
  std::string saved;
  std::uint64_t rebuilds_at_save = 0;
  {
    ThreadCount one(1);
    System s = build();
    runToMidInterval(s, kBefore);
    saved = saveToString(s);
    rebuilds_at_save = s.rebuildCount();
    s.run(kAfter);
    uninterrupted = snapshot(s);
  }
  ASSERT_GT(uninterrupted.rebuilds, rebuilds_at_save) << "the resumed part should cross a rebuild";
  ThreadCount two(2);
  ASSERT_EQ(omp_get_max_threads(), 2);
  System resumed = buildBox(sandLaw(), false);
  loadFromString(resumed, saved);
  resumed.run(kAfter);
  expectSameBits(snapshot(resumed), uninterrupted);
}

TEST(CheckpointState, LoadReplacesTheLawAndTheParameters) {
  LinearSpringParams viscous = sandLaw(0.3);
  viscous.stiffness_mode = LinearSpringParams::StiffnessMode::Constant;
  viscous.constant_normal_stiffness = 2e5;
  viscous.normal_damping_ratio = 0.1;
  System original = makeSystem(viscous, 3e-5, 0.2);
  addSqueezedLattice(original, 3, kRadius, kSqueeze, 0.002, 0.5, 5);
  original.setGravity(Eigen::Vector3d(1.0, 2.0, 3.0));
  original.setTimeStep(1e-8);
  original.run(10);

  System loaded = makeSystem(sandLaw(), 5e-5, 0.0);
  loadFromString(loaded, saveToString(original));
  ASSERT_EQ(loaded.law().index(), 1u);
  const LinearSpringParams& p = std::get<1>(loaded.law()).params();
  EXPECT_EQ(p.stiffness_mode, LinearSpringParams::StiffnessMode::Constant);
  EXPECT_EQ(p.constant_normal_stiffness, 2e5);
  EXPECT_EQ(p.friction, 0.3);
  EXPECT_EQ(p.normal_damping_ratio, 0.1);
  EXPECT_EQ(loaded.params().skin, 3e-5);
  EXPECT_EQ(loaded.params().local_damping, 0.2);
  EXPECT_EQ(loaded.params().gravity, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(loaded.timeStep(), 1e-8);
  EXPECT_EQ(loaded.stepCount(), 10u);
}

TEST(CheckpointState, TruncatedOrDamagedCheckpointsAreRefused) {
  const System original = buildSmallBox();
  const std::string bytes = saveToString(original);

  // Every shorter stream, whether or not the reader knows its size.
  for (bool tell_size : {true, false})
    for (std::size_t length = 0; length < bytes.size(); ++length) {
      System s = buildBox(sandLaw(), false);
      const std::string message = stateErrorOf([&] { loadFromString(s, bytes.substr(0, length), tell_size); });
      ASSERT_NE(message.find("checkpoint is truncated"), std::string::npos)
          << "length " << length << " of " << bytes.size() << ": '" << message << "'";
    }

  // A flipped bit inside a position: the blocks read, the checksum does not match.
  {
    std::string damaged = bytes;
    damaged[elementsOf(damaged, "particles.position.x") + 8 * 5 + 3] ^= 0x04;
    System s = buildBox(sandLaw(), false);
    std::istringstream in(damaged);
    StateReader r(in, damaged.size());
    loadSystemState(s, r);
    EXPECT_EQ(stateErrorOf([&] { r.finish(); }), "checkpoint checksum does not match: the file is damaged");
  }
  // A flipped bit in a block name.
  {
    std::string damaged = bytes;
    damaged[elementsOf(damaged, "pairs.first") - 16 - 1] ^= 0x01;  // 't' -> 'u'
    System s = buildBox(sandLaw(), false);
    EXPECT_EQ(stateErrorOf([&] { loadFromString(s, damaged); }),
              "checkpoint block 'pairs.first' expected, found 'pairs.firsu'");
  }
  // Any flipped byte anywhere: a StateError, never a crash or another exception.
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ 0xa5);
    System s = buildBox(sandLaw(), false);
    bool refused = false;
    try {
      loadFromString(s, damaged, at % 2 == 0);
    } catch (const StateError&) {
      refused = true;
    }
    ASSERT_TRUE(refused) << "byte " << at << " of " << bytes.size();
  }
}

TEST(CheckpointState, ADifferentWallCountRefusesTheLoadAndLeavesTheSystemAlone) {
  const std::string saved = saveToString(buildSmallBox());
  System five = makeSystem(sandLaw(), 2e-5, 0.7);
  addSqueezedLattice(five, 2, kRadius, kSqueeze, 0.002, 0.5, 5);
  for (const char* name : {"w0", "w1", "w2", "w3", "w4"})
    five.addWall(Wall::plane(name, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()).withMaterial(1e6, 0.0));
  EXPECT_STATE_ERROR(loadFromString(five, saved), "checkpoint holds 6 walls, this system has 5");
  EXPECT_EQ(five.particles().size(), 8u);
  EXPECT_EQ(five.walls().size(), 5u);
  EXPECT_EQ(five.walls()[0].name, "w0");
}

// Content that passes the checksum but cannot be a real engine state (a pair
// naming a particle that does not exist) is refused before anything changes,
// rather than read out of bounds at the next step.
TEST(CheckpointState, InconsistentContentIsRefusedBeforeItChangesTheSystem) {
  // A particle index far out of range, in either level of the neighbour lists.
  for (const std::string block : {"pairs.second", "candidates.second"}) {
    std::string bytes = saveToString(buildSmallBox());
    const std::int32_t far = 1 << 20;
    std::memcpy(bytes.data() + elementsOf(bytes, block), &far, sizeof far);
    resealChecksum(bytes);
    System s = buildBox(sandLaw());
    EXPECT_STATE_ERROR(loadFromString(s, bytes), "checkpoint engine state is inconsistent: " + block + "[0]");
    EXPECT_EQ(s.particles().size(), static_cast<std::size_t>(kPerSide * kPerSide * kPerSide));
    EXPECT_EQ(s.stepCount(), 0u);
  }
  // Indices in range but out of the lists' order, which the fused step and
  // the gather rely on: a row's first member, a second not above its row's
  // particle, a partner entry naming a slot of another particle or repeating one.
  {
    const std::string saved = saveToString(buildSmallBox());
    const auto at = [&saved](const std::string& block, std::size_t k) {
      std::int32_t v = 0;
      std::memcpy(&v, saved.data() + elementsOf(saved, block) + k * sizeof v, sizeof v);
      return v;
    };
    const std::int32_t first0 = at("pairs.first", 0);
    const std::int32_t slot0 = at("pairs.partner_slot", 0), slot1 = at("pairs.partner_slot", 1);
    const std::int32_t owner0 = at("pairs.second", static_cast<std::size_t>(slot0));
    const std::int32_t owner1 = at("pairs.second", static_cast<std::size_t>(slot1));
    struct Edit {
      std::string block;
      std::size_t index;
      std::int32_t value;
      std::string message;
    };
    const std::vector<Edit> edits = {
        {"pairs.first", 0, first0 + 1,
         "pairs.first[0] = " + std::to_string(first0 + 1) + " is not the particle of its row, " +
             std::to_string(first0)},
        {"pairs.second", 0, first0,
         "pairs.second[0] = " + std::to_string(first0) + " is not above its row's particle " + std::to_string(first0)},
        {"pairs.partner_slot", 1, slot0,
         owner0 == owner1 ? "pairs.partner_slot[1] = " + std::to_string(slot0) + " does not ascend for particle " +
                                std::to_string(owner1)
                          : "pairs.partner_slot[1] = " + std::to_string(slot0) + " is a slot of particle " +
                                std::to_string(owner0) + ", not of " + std::to_string(owner1)},
        {"candidates.second", 0, 0, "candidates.second[0] = 0 is not above its row's particle"},
    };
    for (const Edit& e : edits) {
      std::string bytes = saved;
      std::memcpy(bytes.data() + elementsOf(bytes, e.block) + e.index * sizeof e.value, &e.value, sizeof e.value);
      resealChecksum(bytes);
      System s = buildBox(sandLaw());
      EXPECT_STATE_ERROR(loadFromString(s, bytes), "checkpoint engine state is inconsistent: " + e.message);
      EXPECT_EQ(s.stepCount(), 0u);
    }
  }
  // Wall candidates naming a particle beyond the rows, or out of their order.
  {
    const std::string saved = saveToString(buildSmallBox());
    const auto at = [&saved](const std::string& block, std::size_t k) {
      std::int32_t v = 0;
      std::memcpy(&v, saved.data() + elementsOf(saved, block) + k * sizeof v, sizeof v);
      return v;
    };
    const std::int32_t p0 = at("wall_candidates.particle", 0), w0 = at("wall_candidates.wall", 0);
    const std::int32_t far = 1 << 20;
    std::string beyond = saved;
    std::memcpy(beyond.data() + elementsOf(beyond, "wall_candidates.particle"), &far, sizeof far);
    resealChecksum(beyond);
    System s = buildBox(sandLaw());
    EXPECT_STATE_ERROR(
        loadFromString(s, beyond),
        "checkpoint engine state is inconsistent: wall_candidates.particle[0] = 1048576 is outside [0, ");
    // The second candidate made a copy of the first.
    std::string repeated = saved;
    std::memcpy(repeated.data() + elementsOf(repeated, "wall_candidates.particle") + sizeof p0, &p0, sizeof p0);
    std::memcpy(repeated.data() + elementsOf(repeated, "wall_candidates.wall") + sizeof w0, &w0, sizeof w0);
    resealChecksum(repeated);
    EXPECT_STATE_ERROR(loadFromString(s, repeated), "checkpoint engine state is inconsistent: wall_candidates[1] = (" +
                                                        std::to_string(p0) + ", " + std::to_string(w0) +
                                                        ") is not above the one before it");
    EXPECT_EQ(s.stepCount(), 0u);
  }
  // One double of a block (its element k) replaced: refused with `message`, the system untouched.
  const auto expect_double_refused = [](const std::string& block, std::size_t k, double value,
                                        const std::string& message) {
    std::string bytes = saveToString(buildSmallBox());
    std::memcpy(bytes.data() + elementsOf(bytes, block) + k * sizeof value, &value, sizeof value);
    resealChecksum(bytes);
    System s = buildBox(sandLaw());
    EXPECT_STATE_ERROR(loadFromString(s, bytes), message);
    EXPECT_EQ(s.stepCount(), 0u);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // A wall's travel that would switch off the staleness test.
  for (const std::string block : {"walls[2].travel_since_build", "walls[2].travel_since_refresh"})
    expect_double_refused(block, 0, nan, "its travel since the last build or refresh is negative or not finite");
  // A wall's least clearance that would hide its candidates.
  for (const double bad : {nan, -1e-6})
    expect_double_refused("wall_contacts.least_clearance", 3, bad,
                          "checkpoint engine state is inconsistent: wall_contacts.least_clearance holds a value "
                          "that is negative or not a number");
  // A displacement bound that would switch off the staleness test.
  for (const std::string block : {"neighbours.travel_before_refresh", "neighbours.max_displacement2"})
    expect_double_refused(block, 0, nan, "neighbour displacement bounds are negative or not finite");
  // The step's gravity apart from the parameters' (the measurements read those): 1 m/s^2 sideways.
  expect_double_refused("motion.gravity", 0, 1.0,
                        "motion.gravity and motion.local_damping differ from params.gravity and params.local_damping");
  // A force-list offset that is not finite, or larger than the travel since
  // the cell search saved with it (here set to zero: no offset may be nonzero).
  for (const bool zero_travel : {false, true}) {
    std::string bytes = saveToString(buildSmallBox());
    const float bad = zero_travel ? 1e-7f : std::numeric_limits<float>::quiet_NaN();
    std::memcpy(bytes.data() + elementsOf(bytes, "neighbours.refresh_offset.y"), &bad, sizeof bad);
    if (zero_travel) {
      const double none = 0.0;
      std::memcpy(bytes.data() + elementsOf(bytes, "neighbours.travel_before_refresh"), &none, sizeof none);
    }
    resealChecksum(bytes);
    System s = buildBox(sandLaw());
    EXPECT_STATE_ERROR(loadFromString(s, bytes),
                       "checkpoint engine state is inconsistent: neighbours.refresh_offset holds a value that is not "
                       "finite or exceeds the travel since the cell search (neighbours.travel_before_refresh)");
    EXPECT_EQ(s.stepCount(), 0u);
  }
}

// --- Pair forces kept when asked (System::PairForces::WhenAsked, result_rings.h)

namespace {

// The box, its fused step forwarding the results of slots more than 64
// apart (as beyond 65,536 particles by default) and, when asked only,
// keeping the others in rings of 2,048 slots.
System buildForwardingBox(bool when_asked, bool with_particles = true) {
  System s = buildBox(sandLaw(), with_particles);
  s.setStepSchedule(System::StepSchedule::Fused);
  s.setFarResultsForwarding(0, 64);
  if (when_asked) {
    s.setPairForcesKept(System::PairForces::WhenAsked);
    s.setResultRings(2048, 1);
  }
  s.setTimeStep(1e-8);
  return s;
}

bool throwsLogicErrorSaying(const std::function<void()>& f, const std::string& text) {
  try {
    f();
  } catch (const std::logic_error& e) {
    return std::string(e.what()).find(text) != std::string::npos;
  }
  return false;
}

}  // namespace

// Steps not asked to keep their pair forces leave none to measure: the
// measurements that read them throw, those that do not still work, and the
// steps give the bits of steps that keep them. The step after
// keepPairForcesOfNextStep() keeps them (their bits those of every step's),
// and only that one; computeForces() gives the present ones.
TEST(PairForcesKept, WhenAskedOnlyTheAskedStepsLeaveForcesToMeasure) {
  System every = buildForwardingBox(false), asked = buildForwardingBox(true);
  every.run(200), asked.run(200);
  ASSERT_GT(every.pairs().size(), 2000u);
  EXPECT_TRUE(every.pairForcesCurrent());
  EXPECT_FALSE(asked.pairForcesCurrent());
  const std::string advice = "keepPairForcesOfNextStep";
  EXPECT_TRUE(throwsLogicErrorSaying([&] { netForce(asked, 0); }, advice));
  EXPECT_TRUE(throwsLogicErrorSaying([&] { unbalancedForceRatio(asked); }, advice));
  EXPECT_TRUE(throwsLogicErrorSaying([&] { coordination(asked); }, advice));
  EXPECT_TRUE(throwsLogicErrorSaying([&] { fabricTensor(asked); }, advice));
  EXPECT_TRUE(throwsLogicErrorSaying([&] { pairTorque(asked, 0); }, advice));
  const Region everywhere = Region::box(Eigen::Vector3d::Constant(-1.0), Eigen::Vector3d::Constant(1.0));
  EXPECT_TRUE(throwsLogicErrorSaying([&] { averageStress(asked, everywhere); }, advice));
  EXPECT_GT(kineticEnergy(asked), 0.0);
  asked.keepPairForcesOfNextStep();
  every.step(), asked.step();
  ASSERT_TRUE(asked.pairForcesCurrent());
  for (std::size_t i = 0; i < every.particles().size(); ++i) {
    const Eigen::Vector3d a = netForce(every, i), b = netForce(asked, i);
    ASSERT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * 3), 0) << "particle " << i;
  }
  EXPECT_EQ(std::bit_cast<std::uint64_t>(unbalancedForceRatio(every)),
            std::bit_cast<std::uint64_t>(unbalancedForceRatio(asked)));
  asked.step();
  EXPECT_FALSE(asked.pairForcesCurrent()) << "a request is for one step";
  asked.computeForces();
  EXPECT_TRUE(asked.pairForcesCurrent());
  EXPECT_NO_THROW(unbalancedForceRatio(asked));
}

// A system that does not forward (below 65,536 particles by default) keeps
// its pair forces at every step, asked or not.
TEST(PairForcesKept, WhenAskedAStepThatDoesNotForwardKeepsThemAnyway) {
  System s = buildBox(sandLaw());
  s.setPairForcesKept(System::PairForces::WhenAsked);
  s.setTimeStep(1e-8);
  s.run(20);
  EXPECT_TRUE(s.pairForcesCurrent());
  EXPECT_NO_THROW(unbalancedForceRatio(s));
}

// A checkpoint says whether its force list holds the last step's pair forces
// and whether the next step is to keep them: a resumed run measures what the
// uninterrupted one would.
TEST(PairForcesKept, ACheckpointCarriesWhetherTheForcesAreCurrentAndAsked) {
  System s = buildForwardingBox(true);
  s.run(100);
  ASSERT_FALSE(s.pairForcesCurrent());
  System stale = buildForwardingBox(true, false);
  loadFromString(stale, saveToString(s));
  EXPECT_FALSE(stale.pairForcesCurrent());
  EXPECT_TRUE(throwsLogicErrorSaying([&] { unbalancedForceRatio(stale); }, "keepPairForcesOfNextStep"));
  s.keepPairForcesOfNextStep();
  System resumed = buildForwardingBox(true, false);
  loadFromString(resumed, saveToString(s));
  s.step(), resumed.step();
  EXPECT_TRUE(resumed.pairForcesCurrent()) << "the request was saved";
  EXPECT_EQ(std::bit_cast<std::uint64_t>(unbalancedForceRatio(s)),
            std::bit_cast<std::uint64_t>(unbalancedForceRatio(resumed)));
}

// After steps that kept their pair forces in rings, the list's results are
// older ones, and which rows a step wrote anyway depends on the threads'
// split: neither a refresh (which keeps the pairs that carry a force) nor a
// checkpoint may use them. The run and its checkpoint are then the same
// bytes on 1, 2 and 4 threads.
TEST(PairForcesKept, AfterStepsInRingsACheckpointIsTheSameOnAnyThreadCount) {
  std::string saved_on_one;
  for (int threads : {1, 2, 4}) {
    const ThreadCount team(threads);
    System s = buildForwardingBox(true);
    s.setTimeStep(3e-8);  // s, near the critical step: the walls travel far enough to refresh
    const std::uint64_t updates = s.refreshCount() + s.rebuildCount();
    s.run(1500);
    ASSERT_FALSE(s.pairForcesCurrent());
    ASSERT_GT(s.refreshCount() + s.rebuildCount(), updates) << "the run must refresh its force list";
    const std::string saved = saveToString(s);
    if (threads == 1) {
      saved_on_one = saved;
    } else {
      EXPECT_TRUE(saved == saved_on_one) << threads << " threads";
    }
  }
}
