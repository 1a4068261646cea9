// Bitwise-identical results on 1, 2 and 4 threads, and between repeated runs.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>

#include "fused_loop.h"
#include "fused_step.h"
#include "measurements.h"
#include "parallel.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

namespace {

struct Snapshot {
  std::vector<double> state;   // every real column of every particle
  std::vector<double> forces;  // the last net force and pair torque of every particle
  std::vector<double> wall_forces;
  std::size_t contacts = 0;
  std::uint64_t rebuilds = 0;
  std::size_t handed_bytes = 0;     // what the fused step keeps of the results it hands between threads
  std::size_t cut_line_bytes = 0;   // and of the record lines it asks for across the threads' cut
  std::size_t forwarded_bytes = 0;  // and of the far results it forwards
  std::size_t ring_bytes = 0;       // its rings of results (result_rings.h)
  bool last_step_in_rings = false;  // the step before the last left its pair forces in the rings
};

// Where the fused step keeps the results of the steps that need not keep
// them in the force list (result_rings.h): 0, in the list.
struct Rings {
  std::size_t slots = 0;
  std::size_t run_ahead_blocks = 1;
  bool always_run_ahead = false;
};

// About 4900 frictional spheres (per_side cubed) in a box whose lid descends and shears, with
// local damping (which turns any round-off difference into a sign flip).
// With `forward_distance` > 0, the fused step forwards the results of the
// slots whose members lie more than `forward_distance` apart, at any size;
// with rings, every step but the last keeps its results in them. With
// `large_blocks`, the fused step's blocks are kLargeBlockSize at any size.
Snapshot runPacking(int threads, bool fused_passes = false, std::size_t forward_distance = 0, int steps = 3000,
                    Rings rings = {}, int per_side = 17, bool large_blocks = false) {
  omp_set_num_threads(threads);
  System s = makeSystem(sandLaw(), 2e-5, 0.7);
  s.setStepSchedule(fused_passes ? System::StepSchedule::Fused : System::StepSchedule::TwoPasses);
  if (large_blocks) s.setLargeFusedBlocks(0);
  if (forward_distance > 0) s.setFarResultsForwarding(0, forward_distance);
  if (rings.slots > 0) {
    s.setPairForcesKept(System::PairForces::WhenAsked);
    s.setResultRings(rings.slots, rings.run_ahead_blocks, rings.always_run_ahead);
  }
  const double r = 1e-4, squeeze = 0.002;
  addSqueezedLattice(s, per_side, r, squeeze, 0.002, 0.5, 99);
  // More than a small system, which may step on one thread at times (System::step's team choice).
  EXPECT_GT(s.particles().size(), System::kTeamChoiceUpToParticles);
  addBoxWalls(s, latticeSide(per_side, r, squeeze), 1e6, 0.475);
  s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -1.0);
  for (std::size_t i = 0; i < s.particles().size(); i += 3) s.particles().flags()[i] |= flag::kRotationLocked;
  s.setTimeStep(1e-8);
  s.run(static_cast<std::uint64_t>(steps - 1));
  Snapshot snap;
  snap.last_step_in_rings = !s.pairForcesCurrent();
  s.keepPairForcesOfNextStep();
  s.step();
  for (std::size_t c = 0; c < ParticleStore::kArrayCount; ++c) {
    const auto& col = s.particles().rawArray(c);
    snap.state.insert(snap.state.end(), col.begin(), col.end());
  }
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    const Eigen::Vector3d f = netForce(s, i), t = pairTorque(s, i);
    snap.forces.insert(snap.forces.end(), {f.x(), f.y(), f.z(), t.x(), t.y(), t.z()});
  }
  for (const Wall& w : s.walls()) {
    for (int c = 0; c < 3; ++c) snap.wall_forces.insert(snap.wall_forces.end(), {w.force[c], w.moment[c]});
    snap.wall_forces.insert(snap.wall_forces.end(),
                            {w.normal_force, w.contact_stiffness_sum, static_cast<double>(w.contact_count)});
  }
  snap.contacts = coordination(s).contacts;
  snap.rebuilds = s.rebuildCount();
  for (const MemoryPart& part : s.memoryBreakdown())
    if (part.what == "handed_results")
      snap.handed_bytes = part.bytes;
    else if (part.what == "cut_lines")
      snap.cut_line_bytes = part.bytes;
    else if (part.what == "forwarded_results")
      snap.forwarded_bytes = part.bytes;
    else if (part.what == "result_rings")
      snap.ring_bytes = part.bytes;
  omp_set_num_threads(omp_get_num_procs());
  return snap;
}

bool bitwiseEqual(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(Determinism, SameResultsBitForBitOn1And2And4Threads) {
  const Snapshot one = runPacking(1);
  ASSERT_GT(one.contacts, 5000u) << "the packing should be busy with contacts";
  ASSERT_GT(one.rebuilds, 1u) << "the run should cross neighbour rebuilds";
  for (int threads : {2, 4, 1}) {
    const Snapshot other = runPacking(threads);
    EXPECT_TRUE(bitwiseEqual(one.state, other.state)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(one.forces, other.forces)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(one.wall_forces, other.wall_forces)) << threads << " threads";
    EXPECT_EQ(one.contacts, other.contacts);
  }
}

// The fused step (pair forces and motion block by block, each thread's rows
// that reach a later thread's particles computed first) against the two
// passes over all particles: the same bits, whichever runs on how many threads,
// the gathering threads reading the cut's results from their handed copies,
// the later threads computing pairs ahead while they ask for the lines across
// the cut (cut_lines.h), and the walls' totals summed on from thread to
// thread (force, moment, normal force, stiffness sum and contacts compared).
// It fails when the reaching rows are left to their blocks.
TEST(Determinism, FusedPassesGiveTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false);
  ASSERT_GT(two_passes.contacts, 5000u) << "the packing should be busy with contacts";
  for (int threads : {1, 2, 3, 4}) {
    const Snapshot fused = runPacking(threads, true);
    EXPECT_TRUE(bitwiseEqual(two_passes.state, fused.state)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(two_passes.forces, fused.forces)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(two_passes.wall_forces, fused.wall_forces)) << threads << " threads";
    // Beyond one thread the pairs across the cut were handed over (handed_results.h)
    // and their second members' record lines found (cut_lines.h).
    EXPECT_EQ(fused.handed_bytes > 0, threads > 1) << threads << " threads";
    EXPECT_EQ(fused.cut_line_bytes > 0, threads > 1) << threads << " threads";
  }
  EXPECT_TRUE(bitwiseEqual(two_passes.state, runPacking(2, false).state)) << "two passes, 2 threads";
}

// The same on a packing large enough (15,625 spheres, 15 blocks a thread on
// 2) that a later thread's run ahead of its first move ends before its last
// block, for a short run; and in the blocks of large systems (kLargeBlockSize,
// 8 a thread on 2), on 1 to 3 threads.
TEST(Determinism, FusedPassesOnALargerPackingGiveTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false, 0, 60, {}, 25);
  for (const bool large_blocks : {false, true})
    for (int threads : {1, 2, 3}) {
      if (threads == 1 && !large_blocks) continue;  // FusedPassesGiveTheBitsOfTwoPasses has it
      const Snapshot fused = runPacking(threads, true, 0, 60, {}, 25, large_blocks);
      const std::string what = std::to_string(threads) + " threads" + (large_blocks ? ", large blocks" : "");
      EXPECT_TRUE(bitwiseEqual(two_passes.state, fused.state)) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.forces, fused.forces)) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.wall_forces, fused.wall_forces)) << what;
      EXPECT_EQ(fused.cut_line_bytes > 0, threads > 1) << what;
    }
}

// The fused step forwarding the results of far pairs to their gather
// (forwarded_results.h; by default only beyond 65,536 particles, here for
// the slots whose members lie more than 64 apart), against the two passes:
// the same bits on 1, 2 and 4 threads, the copies of pairs across the
// threads' cut among them. It fails when the copies are left out.
TEST(Determinism, ForwardedFarResultsGiveTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false);
  ASSERT_GT(two_passes.rebuilds, 1u) << "the run should cross neighbour rebuilds (each finds the entries again)";
  for (int threads : {1, 2, 4}) {
    const Snapshot forwarded = runPacking(threads, true, 64);
    EXPECT_TRUE(bitwiseEqual(two_passes.state, forwarded.state)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(two_passes.forces, forwarded.forces)) << threads << " threads";
    EXPECT_TRUE(bitwiseEqual(two_passes.wall_forces, forwarded.wall_forces)) << threads << " threads";
    EXPECT_GT(forwarded.forwarded_bytes, 0u) << threads << " threads";
    EXPECT_EQ(forwarded.handed_bytes, 0u) << "a step forwards or hands over, not both";
  }
}

// The same, short (300 steps on 2 threads), for the sanitizer build, which
// leaves the long one out (scripts/test).
TEST(Determinism, ForwardedFarResultsShortRunGivesTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false, 0, 300);
  const Snapshot forwarded = runPacking(2, true, 64, 300);
  EXPECT_TRUE(bitwiseEqual(two_passes.state, forwarded.state));
  EXPECT_TRUE(bitwiseEqual(two_passes.forces, forwarded.forces));
  EXPECT_GT(forwarded.forwarded_bytes, 0u);
}

// The fused step keeping its results in rings of 2,048 slots (result_rings.h;
// by default 65,536, and only beyond 65,536 particles), against the two
// passes: the same bits on 1, 2 and 4 threads, the packing's 3,400 particles
// about 9,000 slots, so that each ring wraps several times a step. Forwarded
// by distance (64 apart) and then by the rings' bound alone (a distance no
// pair reaches): the slots the rings would have overwritten by their gather
// must be forwarded, the reaching rows' results read from the list by the
// later threads and copied into the ring for the thread's own gathers.
TEST(Determinism, ResultRingsGiveTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false);
  ASSERT_GT(two_passes.rebuilds, 1u) << "the run should cross neighbour rebuilds (each finds the entries again)";
  for (const std::size_t distance : {std::size_t{64}, std::size_t{1} << 30})
    for (int threads : {1, 2, 4}) {
      const Snapshot ringed = runPacking(threads, true, distance, 3000, Rings{2048, 1});
      const std::string what = std::to_string(threads) + " threads, distance " + std::to_string(distance);
      EXPECT_TRUE(ringed.last_step_in_rings) << what;
      EXPECT_GT(ringed.ring_bytes, 0u) << what;
      EXPECT_GT(ringed.forwarded_bytes, 0u) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.state, ringed.state)) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.forces, ringed.forces)) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.wall_forces, ringed.wall_forces)) << what;
    }
}

// The same, short, for the sanitizer build; and with the pair pass as far
// ahead of every gather as it may (on any thread count): two blocks in a ring
// whose bound then forwards the partners about 150-240 rows back (the
// lattice's layers lie 225 apart), and the default four blocks in a ring
// that holds little more than their slots; and two large blocks
// (kLargeBlockSize, whose reach the rings' bound then counts) in a ring of
// 8,192 slots.
TEST(Determinism, ResultRingsShortRunGivesTheBitsOfTwoPasses) {
  const Snapshot two_passes = runPacking(1, false, 0, 300);
  struct Case {
    Rings rings;
    bool large_blocks;
  };
  for (const Case c : {Case{Rings{4096, 2}, false}, Case{Rings{4096, 2, true}, false},
                       Case{Rings{8192, 4, true}, false}, Case{Rings{8192, 2, true}, true}})
    for (int threads : {1, 2}) {
      const Rings& rings = c.rings;
      const Snapshot ringed = runPacking(threads, true, std::size_t{1} << 30, 300, rings, 17, c.large_blocks);
      const std::string what = std::to_string(threads) + " threads, " + std::to_string(rings.slots) + " slots, " +
                               std::to_string(rings.run_ahead_blocks) + (c.large_blocks ? " large" : "") + " blocks" +
                               (rings.always_run_ahead ? " ahead at every block" : "");
      EXPECT_TRUE(ringed.last_step_in_rings) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.state, ringed.state)) << what;
      EXPECT_TRUE(bitwiseEqual(two_passes.forces, ringed.forces)) << what;
    }
}

// The rows the fused step computes before any thread moves: every row of the
// range [0, 12) with a partner at 12 or beyond, in runs, rows closer than the
// gap merged in (computing a row early is always allowed).
TEST(FusedStep, ComputesFirstTheRowsReachingPastItsRangeInMergedRuns) {
  // Rows 0-11 (second members): {1, 2}, {3, 13}, {}, {5}, {6, 12}, {}, {7}, {}, {}, {11}, {11, 15}, {}.
  const std::vector<std::int32_t> second = {1, 2, 3, 13, 5, 6, 12, 7, 11, 11, 15};
  const std::vector<std::int32_t> row = {0, 2, 4, 4, 5, 7, 7, 8, 8, 8, 9, 11, 11};
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  detail::findReachingRows(row.data(), second.data(), 0, 12, runs, 4);
  // Rows 1 and 4 reach (2 rows apart: one run); row 10 reaches, 5 rows after that run.
  const std::vector<std::pair<std::size_t, std::size_t>> expected = {{1, 5}, {10, 11}};
  EXPECT_EQ(runs, expected);
  // Row 9's partner 11 is inside the range: from 10 on, nothing reaches 16.
  detail::findReachingRows(row.data(), second.data(), 9, 12, runs, 4);
  EXPECT_EQ(runs, (std::vector<std::pair<std::size_t, std::size_t>>{{10, 11}}));
  // The step's own gap is wider than these 5 rows: one run.
  static_assert(detail::kEarlyRunGap > 5);
  detail::findReachingRows(row.data(), second.data(), 0, 12, runs);
  EXPECT_EQ(runs, (std::vector<std::pair<std::size_t, std::size_t>>{{1, 11}}));
}

// The particles of a thread's range that an earlier thread reads are those
// with a partner slot below the range's first row; their record lines, two
// records a line, each once, and the blocks from the range's start that hold
// them.
TEST(FusedStep, FindsTheRecordLinesAnEarlierThreadReads) {
  // 1800 particles, row i holding slot i; the range [600, 1800) begins at row
  // 600. Particles 600, 601, 1300 and 1304 have a partner slot below it (5);
  // 602 only one in the range (650); 1303 has none, though 1304 after it does.
  const std::size_t n = 1800, begin = 600;
  std::vector<std::int32_t> row(n + 1), partner_start(n + 1, 0), partner_slot;
  for (std::size_t i = 0; i <= n; ++i) row[i] = static_cast<std::int32_t>(i);
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 600 || i == 601 || i == 1300 || i == 1304) partner_slot.push_back(5);
    if (i == 602 || i == 1304) partner_slot.push_back(650);
    partner_start[i + 1] = static_cast<std::int32_t>(partner_slot.size());
  }
  SlotView v{};
  v.row = row.data(), v.partner_start = partner_start.data(), v.partner_slot = partner_slot.data();
  CutLines cut;
  cut.find(v, 7, begin, n, 512);
  static_assert(kRecordsPerLine == 2);
  EXPECT_EQ(std::vector<std::int32_t>(cut.record_line.begin(), cut.record_line.end()),
            (std::vector<std::int32_t>{300, 650, 652}));  // 600 and 601 share line 300
  EXPECT_EQ(cut.blocks, 2u) << "1304 lies in the range's second block of 512";
  EXPECT_TRUE(cut.foundFor(7, begin, n, 512));
  EXPECT_FALSE(cut.foundFor(7, begin, n - 1, 512));
  EXPECT_FALSE(cut.foundFor(8, begin, n, 512));
  EXPECT_FALSE(cut.foundFor(7, begin, n, 1024)) << "found for blocks of another size";
  cut.find(v, 7, begin, n, 1024);
  EXPECT_EQ(cut.blocks, 1u) << "1304 lies in the range's first block of 1024";
}

// LinesAhead asks for every record line and every line of the copies once,
// spread over the calls it was told of, and then for nothing more.
TEST(FusedStep, LinesAheadAsksForEveryLineOnceOverItsCalls) {
  std::vector<double> records(64 * kRecordWidth);
  const std::vector<std::int32_t> lines = {1, 4, 5, 9, 20};
  std::vector<PairResult> copies(5);  // 240 bytes: 4 lines
  LinesAhead ahead;
  ahead.record_line = lines.data(), ahead.record_line_end = lines.data() + lines.size();
  ahead.pos = ahead.vel = ahead.spin = records.data();
  ahead.copies = reinterpret_cast<const char*>(copies.data()), ahead.copy_bytes = sizeof(PairResult) * copies.size();
  ahead.spread(2);
  EXPECT_EQ(ahead.record_lines_per_call, 3u);
  EXPECT_EQ(ahead.copy_lines_per_call, 2u);
  ahead.next();
  EXPECT_EQ(ahead.record_line, lines.data() + 3);
  EXPECT_EQ(ahead.copy_offset, 128u);
  EXPECT_FALSE(ahead.done());
  ahead.next();
  EXPECT_TRUE(ahead.done());
  ahead.next();
  EXPECT_EQ(ahead.record_line, lines.data() + lines.size());
  EXPECT_EQ(ahead.copy_offset, 256u);
}

// The fused step keeps those rows while the force list stays: a new list is
// told apart by its serial, a copy (the same pairs) keeps it.
TEST(FusedStep, EveryNewForceListHasANewSerial) {
  const PairList a, b;
  EXPECT_NE(a.serial, b.serial);
  const PairList copy = a;
  EXPECT_EQ(copy.serial, a.serial);
  System s = makeSystem(sandLaw());
  addSqueezedLattice(s, 6, 1e-3, 0.01, 0.1, 0.01, 7);
  s.useAutomaticTimeStep(0.2);
  s.setStepSchedule(System::StepSchedule::Fused);
  s.step();
  const std::uint64_t before = s.pairs().serial;
  s.invalidateNeighbours();
  s.step();
  EXPECT_NE(s.pairs().serial, before) << "a rebuilt force list must not pass for the old one";
}

// By default the step is fused from kFusedStepFromParticles particles on, and
// on one thread at any size (the same bits: a choice of speed only); either
// schedule can be forced.
TEST(FusedStep, TheDefaultScheduleFusesLargeSystemsAndSingleThreads) {
  struct RestoreThreads {  // the thread count the other tests expect, however this one ends
    int count = omp_get_max_threads();
    ~RestoreThreads() { omp_set_num_threads(count); }
  } restore;
  omp_set_num_threads(2);
  System s = makeSystem(sandLaw());
  addSqueezedLattice(s, 10, 1e-3, 0.01, 0.1, 0.0, 3);
  EXPECT_FALSE(s.fusedPasses()) << s.particles().size() << " particles on 2 threads";
  omp_set_num_threads(1);
  EXPECT_TRUE(s.fusedPasses()) << s.particles().size() << " particles on 1 thread";
  s.setStepSchedule(System::StepSchedule::TwoPasses);
  EXPECT_FALSE(s.fusedPasses()) << "a forced schedule holds on one thread";
  omp_set_num_threads(2);
  s.setStepSchedule(System::StepSchedule::Fused);
  EXPECT_TRUE(s.fusedPasses());
  System big = makeSystem(sandLaw());
  addSqueezedLattice(big, 22, 1e-3, 0.01, 0.1, 0.0, 3);  // 10,648 spheres
  ASSERT_GE(big.particles().size(), System::kFusedStepFromParticles);
  EXPECT_TRUE(big.fusedPasses());
  big.setStepSchedule(System::StepSchedule::TwoPasses);
  EXPECT_FALSE(big.fusedPasses());
}

// A timed choice (the fused step's handing over of the cut's results, a
// small system's team) times both ways in a trial each period and keeps the
// faster; the first calls of each way settle the caches and are not counted.
TEST(TimedChoice, KeepsTheWayItsLastTrialFoundFaster) {
  using C = TimedChoice;
  const auto runPeriod = [](C& choice, std::uint64_t period, double with_s, double without_s) {
    for (std::uint64_t phase = 0; phase < C::kPeriod; ++phase) {
      const std::uint64_t call = period * C::kPeriod + phase;
      const bool first = choice.firstWay(call);
      const bool expected = phase < C::kTrial ? true : phase < 2 * C::kTrial ? false : choice.chosen();
      EXPECT_EQ(first, expected) << phase;
      // The settling calls of each way are slow, whichever it is.
      const double settle = phase % C::kTrial < C::kSettle && phase < 2 * C::kTrial ? 1.0 : 0.0;
      choice.record(call, (first ? with_s : without_s) + settle);
    }
  };
  C choice;
  EXPECT_TRUE(choice.chosen());  // before any trial: the first way
  runPeriod(choice, 0, 2.0e-4, 1.8e-4);
  EXPECT_FALSE(choice.chosen());  // the second way was faster
  runPeriod(choice, 1, 2.0e-4, 2.3e-4);
  EXPECT_TRUE(choice.chosen());  // the machine changed: the first way is faster again
  // A settling call ten times slower than the rest does not sway it.
  C settled;
  for (std::uint64_t call = 0; call < 2 * C::kTrial; ++call) {
    const bool settling = call % C::kTrial < C::kSettle;
    settled.record(call, settled.firstWay(call) ? (settling ? 2e-3 : 1.9e-4) : 2.0e-4);
  }
  EXPECT_TRUE(settled.chosen());
  // A trial whose deciding call went untimed decides nothing, and its times
  // do not weigh in the next trial: there the second way is faster, though
  // the first trial's sums alone would have said otherwise.
  C unfinished;
  for (std::uint64_t call = 0; call + 1 < 2 * C::kTrial; ++call)
    unfinished.record(call, unfinished.firstWay(call) ? 1.0e-4 : 1.0e-3);
  EXPECT_TRUE(unfinished.chosen());  // no choice made: still the first
  runPeriod(unfinished, 1, 2.0e-4, 1.0e-4);
  EXPECT_FALSE(unfinished.chosen());
  // Unequal counts compare by their means: one way lost its first half.
  C uneven;
  for (std::uint64_t call = 0; call < 2 * C::kTrial; ++call) {
    const bool with = uneven.firstWay(call);
    if (with && call < C::kTrial / 2) continue;
    uneven.record(call, with ? 2.2e-4 : 2.1e-4);
  }
  EXPECT_FALSE(uneven.chosen());  // 2.2e-4 a call against 2.1e-4, though its fewer calls sum to less
  // A longer period whose first trial comes later: the first way until then,
  // the trial, then the choice until the next trial.
  const std::uint64_t at = 100;
  C later({4 * C::kPeriod, at});
  EXPECT_EQ(later.period(), 4 * C::kPeriod);
  for (std::uint64_t call = 0; call < at + 2 * C::kTrial; ++call) {
    if (call < at) {
      EXPECT_TRUE(later.firstWay(call)) << call;
    }
    later.record(call, call < at ? 1.0 : later.firstWay(call) ? 3e-4 : 1e-4);  // untimed before the trial
  }
  EXPECT_FALSE(later.chosen());
  EXPECT_FALSE(later.firstWay(at + C::kPeriod)) << "no trial at the default period's calls";
  EXPECT_TRUE(later.firstWay(at + 4 * C::kPeriod)) << "the next trial";
  EXPECT_FALSE(later.firstWay(at + 4 * C::kPeriod + C::kTrial));
  // With a margin the second way must be faster by more than it.
  const auto trialWithMargin = [](double first_s, double second_s) {
    C c({C::kPeriod, 0, 0.1});
    for (std::uint64_t call = 0; call < 2 * C::kTrial; ++call) c.record(call, c.firstWay(call) ? first_s : second_s);
    return c.chosen();
  };
  EXPECT_TRUE(trialWithMargin(1.05e-4, 1.0e-4)) << "5 % faster is within the margin";
  EXPECT_FALSE(trialWithMargin(1.2e-4, 1.0e-4)) << "20 % faster is not";
}

// A small system runs its trial steps (and, where the trial found it faster,
// the rest) on one thread while more are to hand, a large one never; either
// way the bits are those of one thread, and OpenMP's setting is left as it was.
TEST(TeamChoice, ASmallSystemOnTwoThreadsStepsAloneAtTimesWithTheBitsOfOneThread) {
  const auto run = [](int threads, int per_side, std::uint64_t steps) {
    omp_set_num_threads(threads);
    System s = makeSystem(sandLaw(), 2e-5, 0.7);
    const double r = 1e-4, squeeze = 0.002;
    addSqueezedLattice(s, per_side, r, squeeze, 0.002, 0.5, 7);
    addBoxWalls(s, latticeSide(per_side, r, squeeze), 1e6, 0.475);
    s.walls()[5].velocity = Eigen::Vector3d(0.2, 0.0, -1.0);
    s.setTimeStep(1e-8);
    s.run(steps);
    EXPECT_EQ(omp_get_max_threads(), threads) << "the step put OpenMP's thread count back";
    std::pair<std::vector<double>, std::uint64_t> out;
    for (std::size_t c = 0; c < ParticleStore::kArrayCount; ++c) {
      const auto& col = s.particles().rawArray(c);
      out.first.insert(out.first.end(), col.begin(), col.end());
    }
    for (std::size_t i = 0; i < s.particles().size(); ++i) {
      const Eigen::Vector3d f = netForce(s, i);
      out.first.insert(out.first.end(), {f.x(), f.y(), f.z()});
    }
    for (const Wall& w : s.walls()) out.first.insert(out.first.end(), {w.force.x(), w.force.y(), w.force.z()});
    out.second = s.stepsOnOneThread();
    return out;
  };
  // 216 spheres through three trials: each trial's second way runs alone,
  // and the choice may keep it so; no step before the first trial does.
  const std::uint64_t steps = System::kTeamChoiceFirstTrial + 2 * System::kTeamChoicePeriod + 2 * TimedChoice::kTrial;
  const auto one = run(1, 6, steps);
  EXPECT_EQ(one.second, 0u) << "one thread has no team to leave";
  const auto two = run(2, 6, steps);
  EXPECT_TRUE(bitwiseEqual(one.first, two.first));
  EXPECT_GE(two.second, 3 * TimedChoice::kTrial);
  EXPECT_LE(two.second, steps - System::kTeamChoiceFirstTrial - 3 * TimedChoice::kTrial)
      << "each trial's first way runs on the whole team, and every step before the first trial";
  // Before the first trial the whole team, at any size.
  EXPECT_EQ(run(2, 6, System::kTeamChoiceFirstTrial).second, 0u);
  // Inside a parallel region no trial: its nested teams are not the step's to time.
  std::uint64_t nested_alone = 1;
  bool in_parallel = false;
#pragma omp parallel num_threads(2)
#pragma omp single
  {
    in_parallel = omp_in_parallel();  // not when the runtime gave the region one thread
    nested_alone = run(2, 6, System::kTeamChoiceFirstTrial + 2 * TimedChoice::kTrial).second;
  }
  if (in_parallel) {
    EXPECT_EQ(nested_alone, 0u);
  }
  // 4913 spheres, beyond kTeamChoiceUpToParticles: the whole team through the first trial.
  ASSERT_GT(17u * 17u * 17u, System::kTeamChoiceUpToParticles);
  EXPECT_EQ(run(2, 17, System::kTeamChoiceFirstTrial + 2 * TimedChoice::kTrial).second, 0u);
  omp_set_num_threads(omp_get_num_procs());
}

// The step's split of blocks between threads follows the threads' speed.
TEST(BlockSplit, GivesTheFasterThreadMoreBlocks) {
  BlockSplit split;
  split.prepare(2);
  std::size_t first = 0, last = 0;
  split.range(1, 2, 100, first, last);
  EXPECT_EQ(first, 50u);  // nothing learnt yet: an even split
  EXPECT_EQ(last, 100u);
  // Thread 0 took twice as long for its 50 blocks: its share moves halfway to a third.
  split.record(0, 2.0);
  split.record(1, 1.0);
  split.rebalance(2, 100);
  split.range(0, 2, 100, first, last);
  EXPECT_EQ(first, 0u);
  EXPECT_EQ(last, 42u);  // 0.5 * 0.5 + 0.5 / 3 = 0.417
  split.range(1, 2, 100, first, last);
  EXPECT_EQ(first, 42u);
  EXPECT_EQ(last, 100u);
  // The same speeds again and again: a third of the blocks.
  for (int round = 0; round < 20; ++round) {
    split.range(0, 2, 100, first, last);
    split.record(0, 2.0 * static_cast<double>(last - first) / 50.0);
    split.record(1, 1.0 * static_cast<double>(100 - last) / 50.0);
    split.rebalance(2, 100);
  }
  split.range(0, 2, 100, first, last);
  EXPECT_NEAR(static_cast<double>(last), 100.0 / 3.0, 1.0);
  // Another thread count or block count: an even split, not a stale one.
  split.range(1, 3, 100, first, last);
  EXPECT_EQ(first, 33u);
  EXPECT_EQ(last, 66u);
  split.range(0, 2, 60, first, last);
  EXPECT_EQ(last, 30u);
}

// A split with a period learns from the summed times of its runs, once a
// period, the first periods 1, 2, 4, ... runs long: it does not follow each
// run's jitter, and yet learns at once from the first run.
TEST(BlockSplit, WithAPeriodLearnsFromTheSummedRunsOfEachPeriod) {
  BlockSplit split(4);
  split.prepare(2);
  std::size_t first = 0, last = 0;
  const auto cut = [&] {
    split.range(0, 2, 100, first, last);
    return last;
  };
  const auto run = [&](double seconds0, double seconds1) {
    split.record(0, seconds0);
    split.record(1, seconds1);
    split.rebalance(2, 100);
  };
  // The first period is one run: as without a period.
  run(2.0, 1.0);
  EXPECT_EQ(cut(), 42u);
  // The second is two: the first of them changes nothing, however uneven.
  run(1.0, 1.0);
  EXPECT_EQ(cut(), 42u);
  // The second learns from both: 42 blocks in 4 s, 58 in 2 s.
  run(3.0, 1.0);
  EXPECT_EQ(cut(), 34u);  // 0.5 * 0.42 + 0.5 * (42 / 4) / (42 / 4 + 58 / 2) = 0.343
  // From then on four runs (the period): three change nothing.
  for (int r = 0; r < 3; ++r) {
    run(1.0, 5.0);
    EXPECT_EQ(cut(), 34u) << "run " << r;
  }
  run(1.0, 5.0);
  EXPECT_GT(cut(), 34u);
}

// However the split moves, every block runs exactly once per loop.
TEST(BlockSplit, EveryBlockRunsOncePerLoop) {
  omp_set_num_threads(2);
  const std::size_t n = 40 * kBlockSize + 7;
  std::vector<int> runs(blockCount(n), 0);
  std::vector<double> sink(blockCount(n), 0.0);
  BlockSplit split;
  const int loops = 30;
  for (int loop = 0; loop < loops; ++loop)
    forEachBlock(n, split, [&](std::size_t begin, std::size_t end) {
      const std::size_t b = begin / kBlockSize;
      ++runs[b];
      // Later blocks cost more, so the split moves off the middle.
      double x = 0.0;
      for (std::size_t k = begin; k < end + 40 * b; ++k) x += std::sqrt(static_cast<double>(k));
      sink[b] += x;
    });
  for (std::size_t b = 0; b < runs.size(); ++b) EXPECT_EQ(runs[b], loops) << "block " << b;
  // Two ranges, end to end (where the cut lies depends on the timings).
  std::size_t first0 = 0, last0 = 0, first1 = 0, last1 = 0;
  split.range(0, 2, runs.size(), first0, last0);
  split.range(1, 2, runs.size(), first1, last1);
  EXPECT_EQ(first0, 0u);
  EXPECT_EQ(last0, first1);
  EXPECT_EQ(last1, runs.size());
}
