// `dem run` end to end on a tiny cyclic case: the results file holds what the
// run measured, and a run killed with SIGKILL mid-phase and resumed ends in
// the same bits as one never interrupted (on another thread count, too).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <sstream>
#include <thread>

#include "case_file.h"
#include "results_file.h"

namespace fs = std::filesystem;
using namespace dem;

namespace {

// About 350 spheres in a 4-ring stack, one cycle: a few seconds. Soft
// contacts (0.2 GPa) keep the consolidation short (and the test quick under
// the sanitizers).
const char* const kTinyCase = R"(
[case]
name = "tiny_cdss"
test = "cyclic_simple_shear"
seed = 5

[material]
radius_min = "0.1 mm"
radius_max = "0.15 mm"
friction = 0.5
contact_modulus = "0.2 GPa"

[apparatus]
diameter = "2.4 mm"
height = "1.2 mm"
rings = 4

[specimen]
porosity = 0.45
porosity_control = "none"
growth_friction = 0.1
growth_stages = 10
max_settle_steps = 2000

[numerics]
max_inertial_number = 3e-3

[consolidation]
stress = "100 kPa"
# 0.02 would be quicker, but leaves the specimen creeping: held at constant
# height it then relaxes to a small part of the target.
unbalanced_ratio = 0.005
hold_drift = 1e-3

[cyclic]
strain_amplitude = "0.3 %"
frequency = "2 Hz"
max_cycles = 1

[loading]
record_every = 200

[output]
snapshot_every = 5000
checkpoint_steps = 3000
)";

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(DEM_TEST_OUTPUT_DIR) / "run_resume" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fs::path writeCase(const fs::path& dir) {
  const fs::path p = dir / "tiny.toml";
  std::ofstream(p) << kTinyCase;
  return p;
}

// Runs dem with arguments, standard error to `log`; returns the exit status.
int runDem(const std::vector<std::string>& args, const fs::path& log) {
  std::string cmd = std::string("OMP_WAIT_POLICY=PASSIVE '") + DEM_BINARY + "'";
  for (const std::string& a : args) cmd += " '" + a + "'";
  cmd += " >/dev/null 2>'" + log.string() + "'";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t countOf(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  // memcmp must not see the null data() of an empty vector.
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Timings differ between runs; everything else must not.
// So does whether the specimen was prepared or taken from the store.
bool isTiming(const std::string& name) {
  return name.rfind("wall_s", 0) == 0 || name.find("per_s") != std::string::npos || name == "specimen_shared";
}

double summaryValue(const ResultFile& r, const std::string& name) {
  for (const Scalar& s : r.summary)
    if (s.name == name) return s.value;
  ADD_FAILURE() << "no summary value " << name;
  return 0.0;
}

void expectSameResults(const fs::path& a_path, const fs::path& b_path) {
  const ResultFile a = readResultFile(a_path), b = readResultFile(b_path);
  ASSERT_EQ(a.tables.size(), b.tables.size());
  for (std::size_t t = 0; t < a.tables.size(); ++t) {
    ASSERT_EQ(a.tables[t].columns.size(), b.tables[t].columns.size()) << a.tables[t].name;
    for (std::size_t c = 0; c < a.tables[t].columns.size(); ++c)
      EXPECT_TRUE(sameBits(a.tables[t].columns[c].values, b.tables[t].columns[c].values))
          << a.tables[t].name << "/" << a.tables[t].columns[c].name;
  }
  ASSERT_EQ(a.summary.size(), b.summary.size());
  for (std::size_t k = 0; k < a.summary.size(); ++k) {
    if (isTiming(a.summary[k].name)) continue;
    EXPECT_EQ(std::memcmp(&a.summary[k].value, &b.summary[k].value, sizeof(double)), 0) << a.summary[k].name;
  }
  ASSERT_EQ(a.snapshot_count, b.snapshot_count);
  for (std::size_t k = 0; k < a.snapshot_count; ++k) {
    const ParticleSnapshot sa = readSnapshot(a_path, k), sb = readSnapshot(b_path, k);
    EXPECT_EQ(sa.step, sb.step) << "snapshot " << k;
    EXPECT_TRUE(sameBits(sa.position, sb.position)) << "snapshot " << k;
    EXPECT_TRUE(sameBits(sa.velocity, sb.velocity)) << "snapshot " << k;
    EXPECT_TRUE(sameBits(sa.contact_force, sb.contact_force)) << "snapshot " << k;
    EXPECT_EQ(sa.id, sb.id) << "snapshot " << k;
  }
}

// Starts `dem run` on two threads in the background, sends it `signal` once
// its log shows two checkpoints inside the cyclic phase (however slow the
// machine or the sanitizers make it), and waits for it. False if the run
// ended before that. `meanwhile`, if given, runs just before the signal, while the run still goes.
bool signalOnceInShear(const fs::path& case_file, const fs::path& out, const fs::path& log, int signal, int* status,
                       const std::function<void()>& meanwhile = {}) {
  const pid_t child = fork();
  if (child < 0) return false;
  if (child == 0) {
    const std::string o = out.string(), err = log.string(), cf = case_file.string();
    freopen(err.c_str(), "w", stderr);
    freopen("/dev/null", "w", stdout);
    setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
    execl(DEM_BINARY, DEM_BINARY, "run", cf.c_str(), "--out", o.c_str(), "--threads", "2", nullptr);
    _exit(127);
  }
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (countOf(slurp(log), "checkpoint: shear") >= 2) {
      if (meanwhile) meanwhile();
      kill(child, signal);
      waitpid(child, status, 0);
      return true;
    }
    if (waitpid(child, status, WNOHANG) == child) return false;  // finished before the signal
  }
}

}  // namespace

TEST(RunCase, WritesACompleteResultWithTheResolvedCase) {
  const fs::path dir = scratch("complete");
  const fs::path case_file = writeCase(dir);
  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "out").string()}, dir / "log.txt"), 0)
      << slurp(dir / "log.txt");
  const fs::path result = dir / "out" / "result.h5";
  ASSERT_TRUE(isCompleteResult(result));
  EXPECT_TRUE(fs::exists(dir / "out" / "result.xmf"));
  EXPECT_FALSE(fs::exists(dir / "out" / "work")) << "the working files go once the result is whole";
  const ResultFile r = readResultFile(result);
  // The stored case reads back as the case that ran.
  EXPECT_EQ(Case::fromText(r.meta.case_text, "stored").resolvedToml(), Case::fromFile(case_file).resolvedToml());
  auto scalar = [&](const std::string& name) {
    for (const Scalar& s : r.summary)
      if (s.name == name) return s;
    ADD_FAILURE() << "no summary value " << name;
    return Scalar{};
  };
  EXPECT_GT(scalar("particles").value, 100.0);
  EXPECT_GT(scalar("ue_1").value, 0.0);
  EXPECT_EQ(scalar("ue_1").unit, "-");
  EXPECT_EQ(scalar("cycles_run").value, 1.0);
  bool found_cyclic = false;
  for (const Table& t : r.tables) {
    if (t.name != "cyclic") continue;
    found_cyclic = true;
    ASSERT_FALSE(t.columns.empty());
    EXPECT_GT(t.columns.front().values.size(), 10u);
    for (const Column& c : t.columns) EXPECT_FALSE(c.unit.empty()) << c.name;
  }
  EXPECT_TRUE(found_cyclic);
  EXPECT_GE(r.snapshot_count, 3u) << "generation, consolidation, shear";
  // Running into the finished folder again is refused; with --resume it reports it done.
  EXPECT_NE(runDem({"run", case_file.string(), "--out", (dir / "out").string()}, dir / "again.txt"), 0);
  EXPECT_NE(slurp(dir / "again.txt").find("already holds a finished run"), std::string::npos);
  EXPECT_EQ(runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--resume"}, dir / "again.txt"), 0);
}

TEST(RunCase, ResumeAfterSigkillGivesTheSameBits) {
  const fs::path dir = scratch("resume");
  const fs::path case_file = writeCase(dir);
  // The reference: one thread, never interrupted.
  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "whole").string(), "--threads", "1"}, dir / "whole.txt"),
            0)
      << slurp(dir / "whole.txt");

  // The same case on two threads, killed once it has checkpointed inside the cyclic phase.
  const fs::path log = dir / "killed.txt";
  int status = 0;
  const bool killed = signalOnceInShear(case_file, dir / "killed", log, SIGKILL, &status);
  ASSERT_TRUE(killed) << "the run ended before a checkpoint inside the cyclic phase:\n" << slurp(log);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_FALSE(fs::exists(dir / "killed" / "result.h5")) << "a killed run must not leave a result";
  ASSERT_TRUE(fs::exists(dir / "killed" / "work" / "checkpoint.bin"));
  // Without --resume the folder is not silently overwritten.
  EXPECT_NE(runDem({"run", case_file.string(), "--out", (dir / "killed").string()}, dir / "refused.txt"), 0);

  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "killed").string(), "--threads", "2", "--resume"},
                   dir / "resumed.txt"),
            0)
      << slurp(dir / "resumed.txt");
  EXPECT_NE(slurp(dir / "resumed.txt").find("resume: shear"), std::string::npos) << slurp(dir / "resumed.txt");
  expectSameResults(dir / "whole" / "result.h5", dir / "killed" / "result.h5");
}

// A second run into a folder another run is writing refuses at once, and
// leaves the first run's files alone; the lock goes with the first run even
// when it is killed with SIGKILL.
TEST(RunCase, ASecondRunIntoABusyFolderIsRefused) {
  const fs::path dir = scratch("busy");
  const fs::path case_file = writeCase(dir);
  const fs::path out = dir / "out";
  int second = -1, status = 0;
  const bool killed = signalOnceInShear(case_file, out, dir / "first.txt", SIGKILL, &status, [&] {
    second = runDem({"run", case_file.string(), "--out", out.string(), "--resume"}, dir / "second.txt");
  });
  ASSERT_TRUE(killed) << "the run ended before a checkpoint inside the cyclic phase:\n" << slurp(dir / "first.txt");
  EXPECT_EQ(second, 1);
  EXPECT_NE(slurp(dir / "second.txt").find(out.string() + " is in use by another run"), std::string::npos)
      << slurp(dir / "second.txt");
  ASSERT_TRUE(fs::exists(out / "work" / "checkpoint.bin"));
  ASSERT_EQ(runDem({"run", case_file.string(), "--out", out.string(), "--resume"}, dir / "resumed.txt"), 0)
      << slurp(dir / "resumed.txt");
  EXPECT_NE(slurp(dir / "resumed.txt").find("resume: shear"), std::string::npos) << slurp(dir / "resumed.txt");
}

// SIGTERM (or Ctrl-C) asks for a checkpoint and a clean exit: nothing since
// the last checkpoint is lost, and the resumed run is the uninterrupted one.
TEST(RunCase, SigtermWritesACheckpointAndResumeGivesTheSameBits) {
  const fs::path dir = scratch("sigterm");
  const fs::path case_file = writeCase(dir);
  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "whole").string(), "--threads", "1"}, dir / "whole.txt"),
            0)
      << slurp(dir / "whole.txt");
  const fs::path log = dir / "stopped.txt";
  int status = 0;
  ASSERT_TRUE(signalOnceInShear(case_file, dir / "stopped", log, SIGTERM, &status))
      << "the run ended before a checkpoint inside the cyclic phase:\n"
      << slurp(log);
  ASSERT_TRUE(WIFEXITED(status)) << "the run must exit, not die of the signal";
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("stopped on request at step"), std::string::npos) << text;
  EXPECT_EQ(countOf(text, "stopped on request"), 1u) << "one message: " << text;
  EXPECT_FALSE(fs::exists(dir / "stopped" / "result.h5")) << "a stopped run must not leave a result";
  ASSERT_TRUE(fs::exists(dir / "stopped" / "work" / "checkpoint.bin"));
  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "stopped").string(), "--threads", "1", "--resume"},
                   dir / "resumed.txt"),
            0)
      << slurp(dir / "resumed.txt");
  expectSameResults(dir / "whole" / "result.h5", dir / "stopped" / "result.h5");
}

// Two amplitudes of one specimen, the second cycled with half the step: it
// starts its cycling from the specimen the first stored and ends in the bits
// of a run that prepared it.
TEST(RunCase, ASharedSpecimenGivesTheBitsOfOneItPreparedItself) {
  const fs::path dir = scratch("shared_specimen");
  const fs::path case_file = writeCase(dir);
  const fs::path store = dir / "specimens";
  const std::string other_amplitude = "cyclic.strain_amplitude=0.1 %";
  const std::string half_step = "numerics.shear_time_step=1e-5 s";  // the preparation's is 2e-5 s
  ASSERT_EQ(
      runDem({"run", case_file.string(), "--out", (dir / "a").string(), "--specimens", store.string()}, dir / "a.txt"),
      0)
      << slurp(dir / "a.txt");
  EXPECT_NE(slurp(dir / "a.txt").find("specimen: kept for runs with the same preparation"), std::string::npos)
      << slurp(dir / "a.txt");
  std::vector<fs::path> kept;
  for (const auto& e : fs::directory_iterator(store)) kept.push_back(e.path());
  ASSERT_EQ(kept.size(), 1u) << "one folder, no temporary left";
  EXPECT_TRUE(fs::exists(kept[0] / "state.bin"));
  EXPECT_TRUE(fs::exists(kept[0] / "snap_00001.h5")) << "the consolidated specimen's snapshot travels with it";
  // A bound that the smaller amplitude meets only with the smaller step (a
  // third of the strain rate and half the step: a sixth of the first run's
  // inertial number, a third with the preparation's step).
  const ResultFile first = readResultFile((dir / "a" / "result.h5"));
  std::ostringstream bound;
  bound << std::setprecision(17) << "numerics.max_inertial_number=" << summaryValue(first, "inertial_number") / 4.0;

  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "b_shared").string(), "--specimens", store.string(),
                    "--set", other_amplitude, "--set", half_step, "--set", bound.str()},
                   dir / "b_shared.txt"),
            0)
      << slurp(dir / "b_shared.txt");
  const std::string shared_log = slurp(dir / "b_shared.txt");
  EXPECT_NE(shared_log.find("prepared by a run with the same preparation"), std::string::npos) << shared_log;
  EXPECT_EQ(shared_log.find("generate: growing"), std::string::npos) << "it must not prepare its own";

  ASSERT_EQ(runDem({"run", case_file.string(), "--out", (dir / "b_fresh").string(), "--set", other_amplitude, "--set",
                    half_step, "--set", bound.str()},
                   dir / "b_fresh.txt"),
            0)
      << slurp(dir / "b_fresh.txt");
  expectSameResults((dir / "b_shared" / "result.h5"), (dir / "b_fresh" / "result.h5"));
  const ResultFile shared = readResultFile((dir / "b_shared" / "result.h5"));
  const ResultFile fresh = readResultFile((dir / "b_fresh" / "result.h5"));
  EXPECT_EQ(summaryValue(shared, "specimen_shared"), 1.0);
  EXPECT_EQ(summaryValue(fresh, "specimen_shared"), 0.0);
  EXPECT_EQ(summaryValue(shared, "wall_s_run"), summaryValue(shared, "wall_s_shear"));
  EXPECT_EQ(summaryValue(fresh, "wall_s_run"), summaryValue(fresh, "wall_s"));
  // A different amplitude really ran: the cycling differs.
  EXPECT_NE(summaryValue(shared, "ue_1"), summaryValue(first, "ue_1"));
  // With half the step the density scaling that keeps it stable is a quarter.
  EXPECT_EQ(summaryValue(first, "time_step"), 2e-5);
  EXPECT_EQ(summaryValue(shared, "time_step"), 1e-5);
  EXPECT_NEAR(summaryValue(shared, "mass_scale"), 0.25 * summaryValue(first, "mass_scale"),
              1e-9 * summaryValue(first, "mass_scale"));
  EXPECT_NEAR(summaryValue(shared, "inertial_number"), summaryValue(first, "inertial_number") / 6.0,
              1e-6 * summaryValue(first, "inertial_number"));
}

TEST(RunCase, ResumeRefusesACheckpointOfAnotherCase) {
  const fs::path dir = scratch("other_case");
  const fs::path case_file = writeCase(dir);
  const fs::path log = dir / "first.txt";
  // Leave a checkpoint: the run fails on purpose in consolidation (too few
  // steps allowed), after the checkpoint that follows generation.
  EXPECT_NE(
      runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--set", "consolidation.max_steps=1000"},
             log),
      0);
  ASSERT_TRUE(fs::exists(dir / "out" / "work" / "checkpoint.bin")) << slurp(log);
  EXPECT_NE(runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--resume", "--set",
                    "consolidation.max_steps=1000", "--set", "material.friction=0.45"},
                   dir / "second.txt"),
            0);
  EXPECT_NE(slurp(dir / "second.txt").find("different case"), std::string::npos) << slurp(dir / "second.txt");
  // A step limit is bookkeeping, not the case: raised, the run continues to its result.
  EXPECT_EQ(runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--resume", "--set",
                    "consolidation.max_steps=1000000"},
                   dir / "third.txt"),
            0)
      << slurp(dir / "third.txt");
  EXPECT_NE(slurp(dir / "third.txt").find("resume: consolidate"), std::string::npos) << slurp(dir / "third.txt");
  EXPECT_TRUE(isCompleteResult(dir / "out" / "result.h5"));
}

TEST(RunCase, BlowUpStopsWithStepParticleCauseAndADiagnosticSnapshot) {
  const fs::path dir = scratch("blowup");
  const fs::path case_file = writeCase(dir);
  // An overlap bound no packing meets stands in for a blow-up: the guard's path is the same.
  const fs::path log = dir / "log.txt";
  EXPECT_NE(
      runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--set", "numerics.max_overlap=1e-9"}, log),
      0);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("blew up at step"), std::string::npos) << text;
  EXPECT_NE(text.find("particles "), std::string::npos) << text;
  EXPECT_NE(text.find("Likely cause"), std::string::npos) << text;
  EXPECT_TRUE(fs::exists(dir / "out" / "blowup_snapshot.h5"));
  EXPECT_FALSE(fs::exists(dir / "out" / "result.h5")) << "a failed run leaves no result";
  const ParticleSnapshot snap = readSnapshotFile(dir / "out" / "blowup_snapshot.h5");
  EXPECT_GT(snap.id.size(), 100u);
  EXPECT_FALSE(snap.contact_pairs.empty());
}

// A specimen that keeps relaxing out of the band at constant height is
// refused once the holds are used up, not cycled from a wrong sigma_v0.
TEST(RunCase, ASpecimenThatDoesNotHoldItsStressIsRefused) {
  const fs::path dir = scratch("hold_refused");
  const fs::path case_file = writeCase(dir);
  const fs::path log = dir / "log.txt";
  // A band no specimen stays in stands in for one that relaxes away.
  EXPECT_NE(runDem({"run", case_file.string(), "--out", (dir / "out").string(), "--set",
                    "consolidation.hold_tolerance=1e-7", "--set", "consolidation.hold_rounds=2"},
                   log),
            0);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("does not hold its vertical stress at constant height: after 2 holds it came to rest at"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("consolidation.hold_rounds"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "out" / "result.h5")) << "a failed run leaves no result";
}
