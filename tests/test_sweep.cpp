// `dem sweep`: expansion of a sweep file into points (grid x list, stable
// folder names, values that round-trip), one clear message per bad input, and
// whole sweeps of a tiny case: run, skip, rerun, resume after SIGKILL, GNU
// parallel over `--list` and the sweep's own jobs (--jobs) giving the same
// summary as the in-process sweep.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include "case_run.h"
#include "stop_request.h"
#include "sweep_file.h"
#include "sweep_run.h"

namespace fs = std::filesystem;
using namespace dem;

namespace {

// About 350 spheres in a 4-ring stack, one cycle at 20 Hz: about 2 s a run.
// The soft contacts (0.2 GPa) and the loose equilibrium criteria make the
// consolidation short; the fast cycle needs the raised inertial-number bound.
const char* const kTinyCase = R"(
[case]
name = "tiny_sweep"
test = "cyclic_simple_shear"
seed = 5

[material]
radius_min = "0.1 mm"
radius_max = "0.15 mm"
contact_modulus = "0.2 GPa"

[apparatus]
diameter = "2.4 mm"
height = "1.2 mm"
rings = 4

[specimen]
porosity = 0.45
porosity_control = "none"
growth_stages = 10
max_settle_steps = 2000

[numerics]
max_inertial_number = 0.05

[consolidation]
stress = "100 kPa"
unbalanced_ratio = 0.02
# What this tests does not depend on sigma_v0: accept whatever stress the
# tiny loose specimen comes to rest at when its caps are held (often far below
# the target: it creeps at this relaxed ratio).
hold_tolerance = "100 %"
hold_drift = 1e-3
servo_relaxation = 0.9

[cyclic]
strain_amplitude = "0.3 %"
frequency = "20 Hz"
max_cycles = 1

[output]
checkpoint_steps = 2000
)";

// Each test works in its own folder of the build tree, emptied first and left
// behind for a look afterwards.
class SweepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(DEM_TEST_OUTPUT_DIR) / "sweep_tests_out" / info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "cases");
    std::ofstream(dir_ / "cases" / "tiny.toml") << kTinyCase;
  }

  // The sweep file is in dir_/sweeps/, so its case is "../cases/tiny.toml".
  fs::path writeSweep(const std::string& body, const std::string& name = "s.toml") {
    fs::create_directories(dir_ / "sweeps");
    const fs::path p = dir_ / "sweeps" / name;
    std::ofstream(p) << body;
    return p;
  }

  // The message of the SweepError the sweep file gives (empty if none).
  std::string errorOf(const std::string& body) {
    try {
      readSweepFile(writeSweep(body, "bad.toml"));
    } catch (const SweepError& e) {
      return e.what();
    }
    return "";
  }

  // One thread a point, the log into `text`; jobs > 1: the points run as
  // `dem run` processes of jobs_binary_.
  SweepOptions options(const fs::path& out, std::ostringstream& text, int jobs = 1) const {
    SweepOptions o;
    o.out_dir = out;
    o.threads = 1;
    o.jobs = jobs;
    o.dem_binary = jobs_binary_;
    o.status_interval_s = status_interval_s_;
    o.log = &text;
    return o;
  }

  SweepReport run(const Sweep& s, const fs::path& out, std::string* log = nullptr, int jobs = 1) {
    std::ostringstream text;
    SweepReport r = runSweep(s, options(out, text, jobs));
    if (log) *log = text.str();
    return r;
  }

  // A second tiny case beside tiny.toml: another name and seed.
  fs::path writeCase(const std::string& file, const std::string& name, int seed) {
    std::string text = kTinyCase;
    text.replace(text.find("name = \"tiny_sweep\""), std::string("name = \"tiny_sweep\"").size(),
                 "name = \"" + name + "\"");
    text.replace(text.find("seed = 5"), std::string("seed = 5").size(), "seed = " + std::to_string(seed));
    const fs::path p = dir_ / "cases" / file;
    std::ofstream(p) << text;
    return p;
  }

  fs::path dir_;
  fs::path jobs_binary_ = DEM_BINARY;  // what the jobs of run(..., jobs > 1) run
  double status_interval_s_ = 300.0;   // how often they repeat each point's progress
};

const std::string kHead = "[sweep]\nname = \"study\"\ncase = \"../cases/tiny.toml\"\n";

std::string shell(const std::string& word) {
  std::string out = "'";
  for (const char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

int shellStatus(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string dem() { return shell(DEM_BINARY); }

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `dem sweep <sweep> --out <out> --threads 1 --list`, each line split into
// words by a shell, as parallel or sh would run it. Empty on failure.
std::vector<std::vector<std::string>> listedCommands(const fs::path& dir, const fs::path& sweep, const fs::path& out) {
  const fs::path list = dir / "list.txt";
  if (shellStatus(dem() + " sweep " + shell(sweep.string()) + " --out " + shell(out.string()) +
                  " --threads 1 --list > " + shell(list.string())) != 0) {
    ADD_FAILURE() << "dem sweep --list failed";
    return {};
  }
  // Let a shell split each line into words, NUL-separated.
  const fs::path words = dir / "words.bin";
  if (shellStatus("while IFS= read -r line; do eval \"set -- $line\"; printf '%s\\0' \"$@\"; printf '\\n\\0'; done < " +
                  shell(list.string()) + " > " + shell(words.string())) != 0) {
    ADD_FAILURE() << "the shell could not split the --list output";
    return {};
  }
  std::vector<std::vector<std::string>> commands(1);
  const std::string bytes = readText(words);
  for (std::size_t at = 0; at < bytes.size();) {
    const std::size_t end = bytes.find('\0', at);
    const std::string word = bytes.substr(at, end - at);
    if (word == "\n")
      commands.emplace_back();
    else
      commands.back().push_back(word);
    at = end + 1;
  }
  commands.pop_back();
  return commands;
}

// summary.csv as rows of cells (quoted cells as RFC 4180).
std::vector<std::vector<std::string>> readCsv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  const std::string text = readText(p);
  std::vector<std::string> row;
  std::string cell;
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(cell), cell.clear();
    } else if (c == '\n') {
      row.push_back(cell), cell.clear();
      rows.push_back(row), row.clear();
    } else {
      cell += c;
    }
  }
  return rows;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t k = 0; k < header.size(); ++k)
    if (header[k] == name) return k;
  ADD_FAILURE() << "no column '" << name << "' in summary.csv";
  return 0;
}

// The columns that depend on the machine's speed, not on the simulation.
// Timings, and whether a point prepared its specimen or took the stored one
// (a rerun point takes its own from DIR/specimens: the same bits).
bool timingColumn(const std::string& name) {
  return name.rfind("wall_s", 0) == 0 || name.find("_per_s") != std::string::npos ||
         name.rfind("specimen_shared", 0) == 0;
}

// summary.csv without timings and without the folder root: what two ways of running must agree on.
std::vector<std::vector<std::string>> comparableCsv(const fs::path& p) {
  auto rows = readCsv(p);
  std::vector<bool> keep;
  for (const std::string& h : rows.at(0)) keep.push_back(!timingColumn(h));
  for (auto& row : rows) {
    std::vector<std::string> kept;
    for (std::size_t k = 0; k < row.size(); ++k)
      if (keep.at(k)) kept.push_back(row[k]);
    row = kept;
  }
  return rows;
}

fs::file_time_type mtime(const fs::path& p) { return fs::last_write_time(p); }

// Runs `args` (a `dem run` into `folder`) and kills it with SIGKILL once a
// second checkpoint of its cycling is written; false if it ended first.
bool killedInItsCycling(std::vector<std::string> args, const fs::path& folder) {
  const pid_t child = fork();
  if (child < 0) return false;
  if (child == 0) {
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  const fs::path shear_started = folder / "work" / "snapshots" / "snap_00001.h5";
  const fs::path checkpoint = checkpointPath(folder);
  bool killed = false;
  std::optional<fs::file_time_type> first;
  // No time limit: the sanitizers on a loaded machine slow the run many times over.
  while (!killed) {
    std::error_code ec;
    if (fs::exists(shear_started, ec) && fs::exists(checkpoint, ec)) {
      const auto t = fs::last_write_time(checkpoint, ec);
      if (!ec && !first) first = t;
      if (!ec && first && t != *first) {
        kill(child, SIGKILL);
        killed = true;
      }
    }
    int status = 0;
    if (!killed && waitpid(child, &status, WNOHANG) == child) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  int status = 0;
  if (killed) waitpid(child, &status, 0);
  return killed && !fs::exists(resultPath(folder)) && fs::exists(checkpoint);
}

// ---- reading summary.h5 with the plain C API, as another tool would

std::string h5StringAttribute(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  char* text = nullptr;
  H5Aread(a, t, &text);
  std::string s = text ? text : "";
  H5free_memory(text);
  H5Tclose(t);
  H5Aclose(a);
  return s;
}

std::vector<double> h5Numbers(hid_t file, const std::string& path, std::string* unit = nullptr) {
  const hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (d < 0) {
    ADD_FAILURE() << "no dataset " << path;
    return {};
  }
  const hid_t space = H5Dget_space(d);
  std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  if (unit) *unit = h5StringAttribute(d, "unit");
  H5Sclose(space);
  H5Dclose(d);
  return v;
}

std::vector<std::string> h5Strings(hid_t file, const std::string& path) {
  const hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (d < 0) {
    ADD_FAILURE() << "no dataset " << path;
    return {};
  }
  const hid_t space = H5Dget_space(d);
  const hid_t type = H5Dget_type(d);
  std::vector<char*> raw(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data());
  std::vector<std::string> v;
  for (char* s : raw) v.emplace_back(s ? s : "");
  H5Dvlen_reclaim(type, space, H5P_DEFAULT, raw.data());
  H5Tclose(type);
  H5Sclose(space);
  H5Dclose(d);
  return v;
}

std::vector<std::string> h5StringListAttribute(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) {
    ADD_FAILURE() << "no attribute " << name;
    return {};
  }
  const hid_t t = H5Aget_type(a);
  const hid_t space = H5Aget_space(a);
  std::vector<char*> raw(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Aread(a, t, raw.data());
  std::vector<std::string> v;
  for (char* s : raw) v.emplace_back(s ? s : "");
  H5Dvlen_reclaim(t, space, H5P_DEFAULT, raw.data());
  H5Sclose(space);
  H5Tclose(t);
  H5Aclose(a);
  return v;
}

// ---- expansion

TEST_F(SweepTest, GridTimesListExpandsInFileOrder) {
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[grid]
"material.friction" = [0.3, 0.475]
"loading.locked_fraction" = ["0 %", "50 %", "100 %"]
[list]
"cyclic.strain_amplitude" = ["0.03 %", "0.1 %"]
"case.seed" = [1, 2]
[set]
"cyclic.max_cycles" = 3
)"));
  EXPECT_EQ(s.name, "study");
  EXPECT_FALSE(s.multi_case);
  EXPECT_EQ(s.case_files, (std::vector<fs::path>{fs::canonical(dir_ / "cases" / "tiny.toml")}));
  for (const SweepPoint& p : s.points) {
    EXPECT_EQ(p.case_file, s.case_files[0]);
    EXPECT_EQ(p.case_name, "tiny_sweep");
  }
  ASSERT_EQ(s.points.size(), 2u * 3u * 2u);
  // File order, not toml++'s sorted order.
  EXPECT_EQ(s.swept_keys, (std::vector<std::string>{"material.friction", "loading.locked_fraction",
                                                    "cyclic.strain_amplitude", "case.seed"}));
  // The list varies fastest, then the grid's last key.
  EXPECT_EQ(s.points[0].folder, "000_friction=0.3_locked_fraction=0_strain_amplitude=0.03_seed=1");
  EXPECT_EQ(s.points[1].folder, "001_friction=0.3_locked_fraction=0_strain_amplitude=0.1_seed=2");
  EXPECT_EQ(s.points[2].folder, "002_friction=0.3_locked_fraction=50_strain_amplitude=0.03_seed=1");
  EXPECT_EQ(s.points[11].folder, "011_friction=0.475_locked_fraction=100_strain_amplitude=0.1_seed=2");
  const SweepPoint& p = s.points[7];  // friction 0.475, locked 0 %, list element 1
  EXPECT_EQ(p.assignments(), (std::vector<std::string>{"cyclic.max_cycles=3", "material.friction=0.475",
                                                       "loading.locked_fraction=\"0 %\"",
                                                       "cyclic.strain_amplitude=\"0.1 %\"", "case.seed=2"}));
  EXPECT_EQ(p.find("loading.locked_fraction")->written, "0 %");
  EXPECT_EQ(p.find("material.friction")->line, 6);
  EXPECT_DOUBLE_EQ(p.resolved.number("material.friction"), 0.475);
  EXPECT_DOUBLE_EQ(p.resolved.number("cyclic.strain_amplitude"), 0.001);
  EXPECT_EQ(p.resolved.integer("case.seed"), 2);
  EXPECT_EQ(p.resolved.integer("cyclic.max_cycles"), 3);
  // Reading it again gives the same points: folder names are stable.
  const Sweep again = readSweepFile(s.file);
  for (std::size_t k = 0; k < s.points.size(); ++k) EXPECT_EQ(again.points[k].folder, s.points[k].folder);
}

TEST_F(SweepTest, GridOrListAloneAndDottedKeys) {
  const Sweep grid = readSweepFile(writeSweep(kHead + "[grid]\nmaterial.friction = [0.3, 0.4, 0.5]\n"));
  ASSERT_EQ(grid.points.size(), 3u);
  EXPECT_EQ(grid.points[2].folder, "002_friction=0.5");
  const Sweep list = readSweepFile(writeSweep(kHead + "[list]\n\"case.seed\" = [7, 8]\n"));
  ASSERT_EQ(list.points.size(), 2u);
  EXPECT_EQ(list.points[1].folder, "001_seed=8");
  // Folder names use the last part of each key.
  const Sweep several =
      readSweepFile(writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3]\n\"walls.side_friction\" = [0.1]\n"
                                       "\"specimen.growth_friction\" = [0]\n"));
  EXPECT_EQ(several.points[0].folder, "000_friction=0.3_side_friction=0.1_growth_friction=0");
}

TEST_F(SweepTest, ValuesRoundTripThroughCase) {
  // 0.1 + 0.2 needs 17 digits; a float written 1.0 must stay a float.
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[list]
"material.friction" = [0.30000000000000004, 1.0]
"apparatus.diameter" = ["2.4 mm", "2.5mm"]
)"));
  EXPECT_EQ(s.points[0].find("material.friction")->toml, "0.30000000000000004");
  EXPECT_EQ(s.points[0].resolved.number("material.friction"), 0.1 + 0.2);
  EXPECT_EQ(s.points[1].find("material.friction")->toml, "1.0");
  EXPECT_EQ(s.points[1].find("apparatus.diameter")->toml, "\"2.5mm\"");
  EXPECT_DOUBLE_EQ(s.points[1].resolved.number("apparatus.diameter"), 2.5e-3);
  EXPECT_EQ(s.points[1].folder, "001_friction=1.0_diameter=2.5mm");
  // The override text read back by Case gives the same case as the sweep built.
  for (const SweepPoint& p : s.points)
    EXPECT_EQ(Case::fromFile(p.case_file, p.assignments()).resolvedToml(), p.resolved.resolvedToml());
  EXPECT_NE(errorOf(kHead + "[grid]\n\"case.seed\" = [1.0]\n").find("case.seed must be a whole number"),
            std::string::npos);
}

TEST_F(SweepTest, IndexWidthGrowsPastAThousandPoints) {
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[grid]
"case.seed" = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
"material.friction" = [0.00, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09,
  0.10, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19, 0.20, 0.21, 0.22, 0.23, 0.24, 0.25, 0.26, 0.27, 0.28,
  0.29, 0.30, 0.31, 0.32, 0.33, 0.34, 0.35, 0.36, 0.37, 0.38, 0.39, 0.40, 0.41, 0.42, 0.43, 0.44, 0.45, 0.46, 0.47,
  0.48, 0.49, 0.50, 0.51, 0.52, 0.53, 0.54, 0.55, 0.56, 0.57, 0.58, 0.59, 0.60, 0.61, 0.62, 0.63, 0.64, 0.65, 0.66,
  0.67, 0.68, 0.69, 0.70, 0.71, 0.72, 0.73, 0.74, 0.75, 0.76, 0.77, 0.78, 0.79, 0.80, 0.81, 0.82, 0.83, 0.84, 0.85,
  0.86, 0.87, 0.88, 0.89, 0.90, 0.91, 0.92, 0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99]
)"));
  ASSERT_EQ(s.points.size(), 1100u);
  EXPECT_EQ(s.points[0].folder, "0000_seed=1_friction=0.0");
  EXPECT_EQ(s.points[1099].folder, "1099_seed=11_friction=0.99");
}

// ---- bad sweep files: one clear message each, naming the line and the key

TEST_F(SweepTest, EveryBadInputHasAClearMessage) {
  struct Bad {
    std::string body;
    std::vector<std::string> says;
  };
  const std::vector<Bad> cases = {
      {"[sweep\n", {"bad.toml:1", "not valid TOML"}},
      {kHead + "[grdi]\n\"case.seed\" = [1]\n", {"bad.toml:4", "unknown section [grdi]", "[grid]"}},
      {"top = 1\n" + kHead + "[grid]\n\"case.seed\" = [1]\n", {"bad.toml:1", "unknown key 'top'"}},
      {kHead + "cas = \"x\"\n[grid]\n\"case.seed\" = [1]\n",
       {"bad.toml:4", "unknown key 'sweep.cas'", "name and case"}},
      {"[sweep]\nname = \"n\"\n[grid]\n\"case.seed\" = [1]\n", {"bad.toml:1", "needs case ="}},
      {"[grid]\n\"case.seed\" = [1]\n", {"no [sweep] section"}},
      {"[sweep]\ncase = \"../cases/nope.toml\"\n[grid]\n\"case.seed\" = [1]\n",
       {"bad.toml:2", "sweep.case", "no case file at", "cases/nope.toml"}},
      {"[sweep]\nname = \"a/b\"\ncase = \"../cases/tiny.toml\"\n[grid]\n\"case.seed\" = [1]\n",
       {"bad.toml:2", "hold a slash"}},
      {kHead + "[set]\n\"cyclic.max_cycles\" = 2\n", {"nothing to sweep", "[grid]", "[list]"}},
      {kHead + "[grid]\n", {"bad.toml:4", "[grid] is empty"}},
      {kHead + "[grid]\n\"material.friction\" = []\n", {"bad.toml:5", "[grid] material.friction is an empty list"}},
      {kHead + "[grid]\n\"material.friction\" = 0.3\n",
       {"bad.toml:5", "must be an array of the values to sweep", "a fixed value goes in [set]"}},
      {kHead + "[grid]\n\"material.frictoin\" = [0.3]\n", {"bad.toml:5", "unknown case key 'material.frictoin'"}},
      {kHead + "[list]\n\"case.seed\" = [1, 2]\n\"material.friction\" = [0.3, 0.4, 0.5]\n",
       {"bad.toml:6", "material.friction has 3 values but case.seed (line 5) has 2", "same number"}},
      {kHead + "[grid]\n\"case.seed\" = [1, 2]\n[set]\n\"case.seed\" = 3\n",
       {"bad.toml:5", "[grid] case.seed is also given in [set] at line 7"}},
      {kHead + "[grid]\n\"case.seed\" = [1]\n[set]\n\"material.friction\" = [0.3, 0.4]\n",
       {"bad.toml:7", "[set] material.friction is an array", "[grid] or [list]"}},
      {kHead + "[grid]\n\"case.seed\" = [1979-05-27]\n", {"bad.toml:5", "dates, times and tables are not case values"}},
  };
  for (const Bad& b : cases) {
    const std::string message = errorOf(b.body);
    ASSERT_FALSE(message.empty()) << "accepted:\n" << b.body;
    for (const std::string& part : b.says) EXPECT_NE(message.find(part), std::string::npos) << message;
  }
  EXPECT_NE(errorOf("").find("no [sweep] section"), std::string::npos);
  try {
    readSweepFile(dir_ / "missing.toml");
    ADD_FAILURE() << "a missing sweep file was read";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read the sweep file"), std::string::npos) << e.what();
  }
}

TEST_F(SweepTest, InvalidPointIsRefusedBeforeAnythingRuns) {
  // Point 2 of 4 holds friction 20 (out of range); point 3 a unit of the wrong kind.
  const std::string body = kHead + R"(
[grid]
"material.friction" = [0.3, 20]
"loading.locked_fraction" = ["0 %", "50 kPa"]
)";
  const std::string message = errorOf(body);
  EXPECT_NE(message.find("bad.toml:7: [grid] point 2 of 4 (001_friction=0.3_locked_fraction=50kPa)"), std::string::npos)
      << message;
  EXPECT_NE(message.find("loading.locked_fraction"), std::string::npos) << message;
  const std::string out_of_range = errorOf(kHead + "[list]\n\"material.friction\" = [0.3, 20]\n");
  EXPECT_NE(out_of_range.find("bad.toml:5: [list] point 2 of 2 (001_friction=20)"), std::string::npos) << out_of_range;
  EXPECT_NE(out_of_range.find("material.friction = 20 is out of range"), std::string::npos) << out_of_range;
  // A key that does not apply to the case's test.
  const std::string wrong_test = errorOf(kHead + "[list]\n\"triaxial.axial_strain_rate\" = [\"1 %/s\"]\n");
  EXPECT_NE(wrong_test.find("bad.toml:5"), std::string::npos) << wrong_test;
  EXPECT_NE(wrong_test.find("does not apply"), std::string::npos) << wrong_test;

  // Through the command line: a non-zero exit, the message, and no folder made.
  const fs::path sweep = writeSweep(body);
  const fs::path out = dir_ / "out";
  const fs::path err = dir_ / "stderr.txt";
  EXPECT_NE(shellStatus(dem() + " sweep " + shell(sweep.string()) + " --out " + shell(out.string()) + " 2> " +
                        shell(err.string())),
            0);
  EXPECT_NE(readText(err).find("point 2 of 4"), std::string::npos) << readText(err);
  EXPECT_FALSE(fs::exists(out));
}

// ---- the command list for GNU parallel and batch arrays

TEST_F(SweepTest, ListPrintsOneSafeCommandPerPoint) {
  const fs::path sweep = writeSweep(kHead + R"x(
[list]
"case.name" = ["it's", "a b;$(echo no)"]
[set]
"loading.locked_fraction" = "0 %"
)x");
  const fs::path out = dir_ / "out";
  const auto commands = listedCommands(dir_, sweep, out);
  ASSERT_EQ(commands.size(), 2u);
  const Sweep s = readSweepFile(sweep);
  for (std::size_t k = 0; k < 2; ++k) {
    std::vector<std::string> expected = {fs::canonical(DEM_BINARY).string(),
                                         "run",
                                         s.points[k].case_file.string(),
                                         "--out",
                                         (fs::absolute(out) / s.points[k].folder).string(),
                                         "--resume",
                                         "--specimens",
                                         (fs::absolute(out) / "specimens").string(),
                                         "--threads",
                                         "1"};
    for (const std::string& a : s.points[k].assignments()) expected.insert(expected.end(), {"--set", a});
    EXPECT_EQ(commands[k], expected);
  }
  EXPECT_EQ(commands[1].back(), "case.name=\"a b;$(echo no)\"");
}

// ---- running

TEST_F(SweepTest, RunsEveryPointAndWritesTheSummary) {
  const Sweep s = readSweepFile(writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3, 0.5]\n"));
  const fs::path out = dir_ / "out";
  std::string log;
  const SweepReport r = run(s, out, &log);
  EXPECT_EQ(r.finished, 2u);
  EXPECT_EQ(r.failed + r.missing, 0u);
  EXPECT_NE(log.find("point 1/2 (000_friction=0.3): running"), std::string::npos) << log;
  EXPECT_NE(log.find("point 2/2 (001_friction=0.5): finished in"), std::string::npos) << log;
  for (const SweepPoint& p : s.points) EXPECT_TRUE(isCompleteResult(resultPath(out / p.folder)));
  EXPECT_FALSE(fs::exists(out / "summary.csv.tmp"));
  EXPECT_FALSE(fs::exists(out / "summary.h5.partial"));

  const auto rows = readCsv(out / "summary.csv");
  ASSERT_EQ(rows.size(), 3u);
  const auto& h = rows[0];
  ASSERT_GE(h.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(h.begin(), h.begin() + 5),
            (std::vector<std::string>{"index", "folder", "material.friction", "status", "message"}));
  EXPECT_EQ(rows[1][column(h, "folder")], "000_friction=0.3");
  EXPECT_EQ(rows[2][column(h, "material.friction")], "0.5");
  const std::size_t ue = column(h, "ue_1 [-]"), porosity = column(h, "porosity [-]");
  EXPECT_NE(column(h, "mean_stress_consolidated [Pa]"), 0u);
  const ResultFile first = readResultFile(resultPath(out / s.points[0].folder));
  for (std::size_t k = 1; k <= 2; ++k) {
    EXPECT_EQ(rows[k][column(h, "status")], "finished");
    EXPECT_EQ(rows[k][column(h, "message")], "");
    EXPECT_EQ(rows[k].size(), h.size());
    EXPECT_FALSE(rows[k][ue].empty());
  }
  for (const Scalar& sc : first.summary) {
    if (sc.name == "porosity") {
      EXPECT_EQ(std::stod(rows[1][porosity]), sc.value);  // exact digits
    }
  }

  const hid_t f = H5Fopen((out / "summary.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(h5StringAttribute(f, "format"), "dem-sweep-summary");
  EXPECT_EQ(h5StringAttribute(f, "sweep_name"), "study");
  EXPECT_EQ(h5Numbers(f, "/points/index"), (std::vector<double>{0, 1}));
  EXPECT_EQ(h5Numbers(f, "/points/status_code"), (std::vector<double>{0, 0}));
  EXPECT_EQ(h5Numbers(f, "/points/material.friction"), (std::vector<double>{0.3, 0.5}));
  std::string unit;
  const auto stress = h5Numbers(f, "/points/mean_stress_consolidated", &unit);
  EXPECT_EQ(unit, "Pa");
  ASSERT_EQ(stress.size(), 2u);
  EXPECT_EQ(stress[0], std::stod(rows[1][column(h, "mean_stress_consolidated [Pa]")]));
  EXPECT_EQ(h5Strings(f, "/points_text/folder"), (std::vector<std::string>{"000_friction=0.3", "001_friction=0.5"}));
  EXPECT_EQ(h5Strings(f, "/points_text/status"), (std::vector<std::string>{"finished", "finished"}));
  EXPECT_EQ(h5Strings(f, "/points_text/material.friction"), (std::vector<std::string>{"0.3", "0.5"}));
  H5Fclose(f);
}

TEST_F(SweepTest, RunningAgainSkipsFinishedAndRerunsOnlyWhatIsGone) {
  const fs::path file = writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3, 0.5]\n");
  const Sweep s = readSweepFile(file);
  const fs::path out = dir_ / "out";
  run(s, out);
  const fs::path r0 = resultPath(out / s.points[0].folder), r1 = resultPath(out / s.points[1].folder);
  const auto t0 = mtime(r0), t1 = mtime(r1);
  const auto before = comparableCsv(out / "summary.csv");

  std::string log;
  SweepReport r = run(s, out, &log);
  EXPECT_EQ(r.finished, 2u);
  EXPECT_NE(log.find("point 1/2 (000_friction=0.3): skipped (finished)"), std::string::npos) << log;
  EXPECT_NE(log.find("point 2/2 (001_friction=0.5): skipped (finished)"), std::string::npos) << log;
  EXPECT_EQ(log.find("running"), std::string::npos) << log;
  EXPECT_EQ(mtime(r0), t0);
  EXPECT_EQ(mtime(r1), t1);

  fs::remove(r1);
  r = run(s, out, &log);
  EXPECT_EQ(r.finished, 2u);
  EXPECT_NE(log.find("point 1/2 (000_friction=0.3): skipped (finished)"), std::string::npos) << log;
  EXPECT_NE(log.find("point 2/2 (001_friction=0.5): running"), std::string::npos) << log;
  EXPECT_NE(log.find("prepared by a run with the same preparation"), std::string::npos)
      << "the rerun point starts from the specimen it stored:\n"
      << log;
  EXPECT_EQ(mtime(r0), t0);
  EXPECT_TRUE(isCompleteResult(r1));
  EXPECT_EQ(comparableCsv(out / "summary.csv"), before);  // the rerun gives the same numbers

  // An edited sweep must not pass the old results off as its own.
  std::ofstream(file) << kHead + "[grid]\n\"material.friction\" = [0.3, 0.5]\n[set]\n\"cyclic.max_cycles\" = 2\n";
  const SweepReport stale = collectSweep(readSweepFile(file), out);
  EXPECT_EQ(stale.failed, 2u);
  EXPECT_NE(stale.points[0].message.find("holds a run of a different case"), std::string::npos)
      << stale.points[0].message;
}

TEST_F(SweepTest, FailedPointIsRecordedAndTheSweepGoesOn) {
  // Deletion can only loosen: a target of 0.30 fails right after the first consolidation.
  const fs::path file = writeSweep(kHead + R"(
[list]
"specimen.porosity_control" = ["deletion", "none"]
"specimen.porosity" = [0.30, 0.45]
[set]
"specimen.generation_porosity" = 0.45
)");
  const Sweep s = readSweepFile(file);
  const fs::path out = dir_ / "out";
  std::string log;
  const SweepReport r = run(s, out, &log);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_EQ(r.finished, 1u);
  EXPECT_EQ(r.points[0].status, PointStatus::Failed);
  EXPECT_NE(r.points[0].message.find("looser than the target"), std::string::npos) << r.points[0].message;
  EXPECT_NE(log.find("point 1/2 (000_porosity_control=deletion_porosity=0.3): failed: "), std::string::npos) << log;
  const auto rows = readCsv(out / "summary.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1][column(rows[0], "status")], "failed");
  EXPECT_NE(rows[1][column(rows[0], "message")].find("looser than the target"), std::string::npos);
  EXPECT_EQ(rows[1][column(rows[0], "ue_1 [-]")], "");
  EXPECT_EQ(rows[2][column(rows[0], "status")], "finished");

  // --summary-only still knows why, and the command exits non-zero.
  const fs::path err = dir_ / "stderr.txt";
  EXPECT_NE(shellStatus(dem() + " sweep " + shell(file.string()) + " --out " + shell(out.string()) +
                        " --summary-only 2> " + shell(err.string()) + " > /dev/null"),
            0);
  EXPECT_NE(readText(err).find("1 failed"), std::string::npos) << readText(err);
  const auto again = readCsv(out / "summary.csv");
  EXPECT_EQ(again[1][column(again[0], "status")], "failed");
  EXPECT_EQ(again[1][column(again[0], "message")], rows[1][column(rows[0], "message")]);
}

TEST_F(SweepTest, SummaryOnlyOfAnUnrunSweepListsMissingPoints) {
  const fs::path file = writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3, 0.5]\n");
  const SweepReport r = collectSweep(readSweepFile(file), dir_ / "out");
  EXPECT_EQ(r.missing, 2u);
  const auto rows = readCsv(dir_ / "out" / "summary.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].size(), 5u);  // no results, no scalar columns
  EXPECT_EQ(rows[1][column(rows[0], "status")], "missing");
  EXPECT_EQ(rows[1][column(rows[0], "message")], "not run");
}

TEST_F(SweepTest, KilledPointResumesFromItsCheckpoint) {
  // Two cycles and frequent checkpoints, so the kill lands in the cycling.
  const std::string body = kHead + R"(
[list]
"material.friction" = [0.4]
[set]
"cyclic.max_cycles" = 2
"output.checkpoint_steps" = 500
)";
  const Sweep s = readSweepFile(writeSweep(body));
  const fs::path out = dir_ / "out";
  const fs::path folder = out / s.points[0].folder;

  // The point's own `dem run`, as --list gives it, killed once a checkpoint of the cycling is written.
  std::vector<std::string> args = {
      DEM_BINARY, "run", s.points[0].case_file.string(), "--out", folder.string(), "--resume", "--threads", "1"};
  for (const std::string& a : s.points[0].assignments()) args.insert(args.end(), {"--set", a});
  ASSERT_TRUE(killedInItsCycling(args, folder)) << "the run ended before a checkpoint of the cycling appeared";

  std::string log;
  const SweepReport r = run(s, out, &log);
  EXPECT_EQ(r.finished, 1u);
  EXPECT_NE(log.find("point 1/1 (000_friction=0.4): resuming from its checkpoint"), std::string::npos) << log;
  EXPECT_NE(log.find("resume: shear"), std::string::npos) << log;

  // The same numbers as a sweep never interrupted.
  run(s, dir_ / "uninterrupted");
  EXPECT_EQ(comparableCsv(out / "summary.csv"), comparableCsv(dir_ / "uninterrupted" / "summary.csv"));
}

TEST_F(SweepTest, GnuParallelOverTheListGivesTheSameSummary) {
  if (shellStatus("command -v parallel > /dev/null 2>&1") != 0) GTEST_SKIP() << "GNU parallel is not installed";
  const fs::path file = writeSweep(kHead + R"(
[grid]
"material.friction" = [0.3, 0.5]
[list]
"loading.locked_fraction" = ["0 %"]
"case.seed" = [3]
)");
  const Sweep s = readSweepFile(file);
  const fs::path out = dir_ / "parallel";
  const std::string sweep = dem() + " sweep " + shell(file.string()) + " --out " + shell(out.string());
  ASSERT_EQ(
      shellStatus(sweep + " --threads 1 --list | parallel -j2 > " + shell((dir_ / "parallel.log").string()) + " 2>&1"),
      0)
      << readText(dir_ / "parallel.log");
  ASSERT_EQ(shellStatus(sweep + " --summary-only > /dev/null 2>&1"), 0);
  run(s, dir_ / "in_process");
  const auto a = comparableCsv(out / "summary.csv"), b = comparableCsv(dir_ / "in_process" / "summary.csv");
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a, b);
  for (std::size_t k = 1; k < a.size(); ++k) EXPECT_EQ(a[k][column(a[0], "status")], "finished");
}

// ---- several points at a time: --jobs

TEST_F(SweepTest, JobsGiveTheSameSummaryAsOnePointAtATime) {
  const Sweep s = readSweepFile(writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3, 0.4, 0.5]\n"));
  std::string log;
  const SweepReport r = run(s, dir_ / "jobs", &log, 2);
  EXPECT_EQ(r.finished, 3u);
  sigset_t blocked;
  pthread_sigmask(SIG_BLOCK, nullptr, &blocked);
  EXPECT_FALSE(sigismember(&blocked, kForwardedStopSignal)) << "the sweep left the forwarded stop blocked";
  EXPECT_NE(log.find("3 points into"), std::string::npos) << log;
  EXPECT_NE(log.find("2 at a time on 1 thread each"), std::string::npos) << log;
  for (const SweepPoint& p : s.points) {
    const fs::path folder = dir_ / "jobs" / p.folder;
    EXPECT_NE(log.find(pointLabel(s, p) + ": running (its progress in " + (folder / "sweep_log.txt").string() + ")"),
              std::string::npos)
        << log;
    EXPECT_NE(log.find(pointLabel(s, p) + ": finished in"), std::string::npos) << log;
    EXPECT_NE(readText(folder / "sweep_log.txt").find("done: " + resultPath(folder).string()), std::string::npos)
        << readText(folder / "sweep_log.txt");
  }
  run(s, dir_ / "one_at_a_time");
  const auto a = comparableCsv(dir_ / "jobs" / "summary.csv");
  EXPECT_EQ(a.size(), 4u);
  EXPECT_EQ(a, comparableCsv(dir_ / "one_at_a_time" / "summary.csv"));

  EXPECT_NE(log.find("(3 of 3 done)"), std::string::npos) << log;

  // The command line (its jobs exec dem's own image): finished points skipped, a removed one run again.
  fs::remove_all(dir_ / "jobs" / s.points[2].folder);
  const fs::path err = dir_ / "stderr.txt";
  EXPECT_EQ(shellStatus(dem() + " sweep " + shell(s.file.string()) + " --out " + shell((dir_ / "jobs").string()) +
                        " --jobs 2 > /dev/null 2> " + shell(err.string())),
            0);
  const std::string cli = readText(err);
  EXPECT_NE(cli.find("point 2/3 (001_friction=0.4): skipped (finished)"), std::string::npos) << cli;
  EXPECT_NE(cli.find("1 point to run, 2 at a time on 2 threads each"), std::string::npos) << cli;
  EXPECT_NE(cli.find("point 3/3 (002_friction=0.5): finished in"), std::string::npos) << cli;
  EXPECT_EQ(comparableCsv(dir_ / "jobs" / "summary.csv"), a);
}

TEST_F(SweepTest, JobsPrepareASharedSpecimenOnce) {
  // Points that differ only in the cycling share one preparation.
  const Sweep s =
      readSweepFile(writeSweep(kHead + "[grid]\n\"cyclic.strain_amplitude\" = [\"0.2 %\", \"0.25 %\", \"0.3 %\"]\n"));
  std::string log;
  const SweepReport r = run(s, dir_ / "jobs", &log, 2);
  EXPECT_EQ(r.finished, 3u);
  // The second point waited for the first's specimen instead of preparing its own.
  EXPECT_NE(
      log.find(pointLabel(s, s.points[1]) + ": waits for the specimen " + pointLabel(s, s.points[0]) + " prepares"),
      std::string::npos)
      << log;
  std::size_t specimens = 0;
  for (const auto& entry : fs::directory_iterator(dir_ / "jobs" / "specimens")) specimens += entry.is_directory();
  EXPECT_EQ(specimens, 1u);
  for (std::size_t k = 1; k < s.points.size(); ++k)
    EXPECT_NE(readText(dir_ / "jobs" / s.points[k].folder / "sweep_log.txt")
                  .find("prepared by a run with the same preparation"),
              std::string::npos)
        << s.points[k].folder << " prepared a specimen of its own";
  run(s, dir_ / "one_at_a_time");
  EXPECT_EQ(comparableCsv(dir_ / "jobs" / "summary.csv"), comparableCsv(dir_ / "one_at_a_time" / "summary.csv"));
}

TEST_F(SweepTest, JobsRecordAFailedPointAndGoOn) {
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[list]
"specimen.porosity_control" = ["deletion", "none"]
"specimen.porosity" = [0.30, 0.45]
[set]
"specimen.generation_porosity" = 0.45
)"));
  const fs::path out = dir_ / "out";
  std::string log;
  const SweepReport r = run(s, out, &log, 2);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_EQ(r.finished, 1u);
  ASSERT_EQ(r.points[0].status, PointStatus::Failed);
  // The run's own message, not how its process ended.
  EXPECT_NE(r.points[0].message.find("looser than the target"), std::string::npos) << r.points[0].message;
  EXPECT_EQ(r.points[0].message.find("dem: error"), std::string::npos) << r.points[0].message;
  EXPECT_NE(log.find(pointLabel(s, s.points[0]) + ": failed: " + r.points[0].message), std::string::npos) << log;
  EXPECT_NE(readText(sweepErrorPath(out / s.points[0].folder)).find(r.points[0].message), std::string::npos);
  const SweepReport again = collectSweep(s, out);
  EXPECT_EQ(again.points[0].message, r.points[0].message);
  EXPECT_EQ(again.points[1].status, PointStatus::Finished);
}

TEST_F(SweepTest, JobsStopOnRequestAndResume) {
  // Two cycles and frequent checkpoints, so that the stop lands in the cycling.
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[grid]
"material.friction" = [0.3, 0.5]
[set]
"cyclic.max_cycles" = 2
"output.checkpoint_steps" = 500
)"));
  const fs::path out = dir_ / "out";
  // Asked to stop (as by Ctrl-C) once a point is in its cycling: the other
  // may then be anywhere, from its preparation to its end.
  std::atomic<bool> returned{false};
  std::thread asker([&] {
    while (!returned) {
      std::error_code ec;
      bool any = false;
      for (const SweepPoint& p : s.points)
        any = any || (fs::exists(out / p.folder / "work" / "snapshots" / "snap_00001.h5", ec) &&
                      fs::exists(checkpointPath(out / p.folder), ec));
      if (any) {
        requestStop();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  std::ostringstream text;
  bool stopped = false;
  try {
    runSweep(s, options(out, text, 2));
  } catch (const RunStopped&) {
    stopped = true;
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  returned = true;
  asker.join();
  clearStopRequest();
  if (!stopped) GTEST_SKIP() << "the sweep ended before the request to stop reached it:\n" << text.str();
  const std::string log = text.str();
  EXPECT_NE(log.find(" running points write their checkpoints and stop"), std::string::npos) << log;
  int status = 0;
  EXPECT_EQ(waitpid(-1, &status, WNOHANG), -1) << "a job outlived the sweep";
  // A point in its last steps when the request reaches it may still finish
  // (the sweep then says so); at least one stopped, or the sweep would not
  // have thrown RunStopped.
  std::vector<const SweepPoint*> stopped_points;
  for (const SweepPoint& p : s.points) {
    if (log.find(pointLabel(s, p) + ": stopped; it resumes") == std::string::npos) {
      EXPECT_NE(log.find(pointLabel(s, p) + ": finished"), std::string::npos) << log;
      EXPECT_TRUE(isCompleteResult(resultPath(out / p.folder)));
      continue;
    }
    stopped_points.push_back(&p);
    EXPECT_FALSE(isCompleteResult(resultPath(out / p.folder)));
    EXPECT_TRUE(fs::exists(checkpointPath(out / p.folder)));
    EXPECT_NE(readText(out / p.folder / "sweep_log.txt").find("stopped on request"), std::string::npos);
  }
  ASSERT_FALSE(stopped_points.empty()) << log;

  std::string resumed;
  EXPECT_EQ(run(s, out, &resumed, 2).finished, 2u);
  for (const SweepPoint* p : stopped_points)
    EXPECT_NE(resumed.find(pointLabel(s, *p) + ": resuming from its checkpoint"), std::string::npos) << resumed;
  run(s, dir_ / "uninterrupted");
  EXPECT_EQ(comparableCsv(out / "summary.csv"), comparableCsv(dir_ / "uninterrupted" / "summary.csv"));
}

TEST_F(SweepTest, JobsStartAWaitingPointWhenThePreparerFails) {
  // Both points share a preparation that fails (deletion can only loosen).
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[grid]
"cyclic.strain_amplitude" = ["0.2 %", "0.3 %"]
[set]
"specimen.porosity_control" = "deletion"
"specimen.porosity" = 0.30
"specimen.generation_porosity" = 0.45
)"));
  std::string log;
  const SweepReport r = run(s, dir_ / "out", &log, 2);
  EXPECT_EQ(r.failed, 2u);
  EXPECT_NE(log.find(pointLabel(s, s.points[1]) + ": waits for the specimen"), std::string::npos) << log;
  for (const PointRecord& p : r.points)
    EXPECT_NE(p.message.find("looser than the target"), std::string::npos) << p.message;
}

TEST_F(SweepTest, JobsDoNotWaitForAResumedRunsSpecimen) {
  // Two points of one preparation; the first killed in its cycling, then the store emptied:
  // resumed, the first stores no specimen, so the second prepares its own at once.
  const Sweep s = readSweepFile(writeSweep(kHead + R"(
[grid]
"cyclic.strain_amplitude" = ["0.2 %", "0.3 %"]
[set]
"cyclic.max_cycles" = 2
"output.checkpoint_steps" = 500
)"));
  const fs::path out = fs::absolute(dir_ / "out");
  ASSERT_TRUE(killedInItsCycling(pointRunCommand(DEM_BINARY, out, s.points[0], 1), out / s.points[0].folder))
      << "the first point ended before a checkpoint of its cycling";
  fs::remove_all(sweepSpecimenStore(out));
  std::string log;
  EXPECT_EQ(run(s, out, &log, 2).finished, 2u) << log;
  EXPECT_NE(log.find(pointLabel(s, s.points[0]) + ": resuming from its checkpoint"), std::string::npos) << log;
  EXPECT_EQ(log.find("waits for the specimen"), std::string::npos) << log;
  run(s, dir_ / "one_at_a_time");
  EXPECT_EQ(comparableCsv(out / "summary.csv"), comparableCsv(dir_ / "one_at_a_time" / "summary.csv"));
}

TEST_F(SweepTest, JobsTellHowARunWithoutAMessageEnded) {
  // A stand-in for dem: the first point's run exits 3, the second's dies of a signal, neither saying why.
  jobs_binary_ = dir_ / "fake_dem";
  std::ofstream(jobs_binary_) << "#!/bin/sh\necho \"some progress\"\n"
                                 "case \"$*\" in *friction=0.5*) kill -SEGV $$ ;; esac\nexit 3\n";
  fs::permissions(jobs_binary_, fs::perms::owner_all);
  const Sweep s = readSweepFile(writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3, 0.5]\n"));
  const fs::path out = dir_ / "out";
  // An earlier attempt's message in the log must not pass for this one's.
  fs::create_directories(out / s.points[0].folder);
  std::ofstream(out / s.points[0].folder / "sweep_log.txt") << "dem: error: an earlier attempt's failure\n";
  std::string log;
  const SweepReport r = run(s, out, &log, 2);
  ASSERT_EQ(r.failed, 2u) << log;
  const fs::path log0 = out / s.points[0].folder / "sweep_log.txt";
  EXPECT_EQ(r.points[0].message, "its `dem run` ended with exit status 3; see " + log0.string());
  EXPECT_NE(r.points[1].message.find("was ended by signal " + std::to_string(SIGSEGV)), std::string::npos)
      << r.points[1].message;
  // The log keeps both attempts, each under a line naming its command.
  const std::string text = readText(log0);
  EXPECT_NE(text.find("an earlier attempt's failure\n---- dem sweep, "), std::string::npos) << text;
  EXPECT_NE(text.find(jobs_binary_.string() + " run "), std::string::npos) << text;
  EXPECT_NE(text.find("some progress"), std::string::npos) << text;
  EXPECT_NE(log.find("(2 of 2 done)"), std::string::npos) << log;
}

TEST_F(SweepTest, JobsRepeatEachRunningPointsProgress) {
  status_interval_s_ = 0.05;
  const Sweep s = readSweepFile(writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3]\n"));
  std::string log;
  ASSERT_EQ(run(s, dir_ / "out", &log, 2).finished, 1u);
  // The point's own lines, repeated in the sweep's log under the point's name, each only when it changed.
  const std::string name = pointLabel(s, s.points[0]) + ": ";
  std::size_t repeated = 0;
  std::istringstream lines(log);
  std::string last;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(name, 0) != 0) continue;
    const std::string said = line.substr(name.size());
    if (said.rfind("running", 0) == 0 || said.rfind("finished", 0) == 0) continue;
    EXPECT_NE(said, last) << "repeated though unchanged: " << line;
    EXPECT_NE(readText(dir_ / "out" / s.points[0].folder / "sweep_log.txt").find(said), std::string::npos) << said;
    last = said;
    ++repeated;
  }
  EXPECT_GT(repeated, 0u) << log;
}

TEST_F(SweepTest, JobsOptionRefusals) {
  const fs::path file = writeSweep(kHead + "[grid]\n\"material.friction\" = [0.3]\n");
  const fs::path err = dir_ / "stderr.txt";
  const std::string sweep = dem() + " sweep " + shell(file.string()) + " --out " + shell((dir_ / "out").string());
  const std::vector<std::pair<std::string, std::string>> bad = {
      {" --jobs 0", "--jobs: must be a whole number >= 1, got '0'"},
      {" --jobs two", "--jobs: must be a whole number >= 1, got 'two'"},
      {" --jobs 2 --list", "--jobs excludes --list"},
      {" --jobs 2 --summary-only", "--jobs excludes --summary-only"},
  };
  for (const auto& [options, says] : bad) {
    EXPECT_EQ(shellStatus(sweep + options + " > /dev/null 2> " + shell(err.string())), 2) << options;
    EXPECT_NE(readText(err).find(says), std::string::npos) << options << ": " << readText(err);
  }
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

// ---- several case files: cases = [...]

const std::string kTwoCases = "[sweep]\nname = \"multi\"\ncases = [\"../cases/tiny.toml\", \"../cases/tiny_b.toml\"]\n";

TEST_F(SweepTest, MultiCaseSweepCrossesEveryCaseFileWithThePoints) {
  writeCase("tiny_b.toml", "tiny_b", 6);
  const Sweep s = readSweepFile(writeSweep(kTwoCases + R"(
[grid]
"material.friction" = [0.3, 0.5]
[set]
"cyclic.max_cycles" = 2
)"));
  const fs::path a = fs::canonical(dir_ / "cases" / "tiny.toml"), b = fs::canonical(dir_ / "cases" / "tiny_b.toml");
  EXPECT_TRUE(s.multi_case);
  EXPECT_EQ(s.name, "multi");
  EXPECT_EQ(s.case_files, (std::vector<fs::path>{a, b}));
  EXPECT_EQ(s.swept_keys, (std::vector<std::string>{"material.friction"}));
  ASSERT_EQ(s.points.size(), 4u);
  // The case files vary slowest, in the order given; each folder starts with its case's name.
  const std::vector<std::string> folders = {"000_tiny_sweep_friction=0.3", "001_tiny_sweep_friction=0.5",
                                            "002_tiny_b_friction=0.3", "003_tiny_b_friction=0.5"};
  for (std::size_t k = 0; k < 4; ++k) {
    const SweepPoint& p = s.points[k];
    EXPECT_EQ(p.index, k);
    EXPECT_EQ(p.folder, folders[k]);
    EXPECT_EQ(p.case_file, k < 2 ? a : b);
    EXPECT_EQ(p.case_name, k < 2 ? "tiny_sweep" : "tiny_b");
    EXPECT_EQ(p.resolved.name(), p.case_name);
    EXPECT_EQ(p.resolved.integer("case.seed"), k < 2 ? 5 : 6);
    EXPECT_EQ(p.resolved.integer("cyclic.max_cycles"), 2);  // [set] applies to every case file
    EXPECT_DOUBLE_EQ(p.resolved.number("material.friction"), k % 2 ? 0.5 : 0.3);
    EXPECT_EQ(p.assignments(), (std::vector<std::string>{"cyclic.max_cycles=2",
                                                         std::string("material.friction=") + (k % 2 ? "0.5" : "0.3")}));
    EXPECT_EQ(Case::fromFile(p.case_file, p.assignments()).resolvedToml(), p.resolved.resolvedToml());
  }
  const Sweep again = readSweepFile(s.file);
  for (std::size_t k = 0; k < s.points.size(); ++k) EXPECT_EQ(again.points[k].folder, s.points[k].folder);

  // No [grid] and no [list]: one point per case file.
  const Sweep plain = readSweepFile(writeSweep(kTwoCases));
  ASSERT_EQ(plain.points.size(), 2u);
  EXPECT_TRUE(plain.swept_keys.empty());
  EXPECT_EQ(plain.points[0].folder, "000_tiny_sweep");
  EXPECT_EQ(plain.points[1].folder, "001_tiny_b");
  EXPECT_TRUE(plain.points[1].assignments().empty());
  EXPECT_EQ(plain.points[1].resolved.resolvedToml(), Case::fromFile(b).resolvedToml());

  // A list of one is still the cases form; a grid and a list cross it as in the single-case form.
  const Sweep one =
      readSweepFile(writeSweep("[sweep]\ncases = [\"../cases/tiny_b.toml\"]\n[grid]\n"
                               "\"material.friction\" = [0.3, 0.5]\n[list]\n\"case.seed\" = [1, 2]\n"));
  ASSERT_EQ(one.points.size(), 4u);
  EXPECT_TRUE(one.multi_case);
  EXPECT_EQ(one.points[1].folder, "001_tiny_b_friction=0.3_seed=2");
  EXPECT_EQ(one.points[3].folder, "003_tiny_b_friction=0.5_seed=2");

  // Names that are not folder-safe, and the same name in two files: the index keeps folders apart;
  // the name is the file's own, not an override's.
  writeCase("odd.toml", "odd name/x", 1);
  writeCase("twin.toml", "tiny_sweep", 7);
  const Sweep odd = readSweepFile(
      writeSweep("[sweep]\ncases = [\"../cases/odd.toml\", \"../cases/twin.toml\", \"../cases/tiny.toml\"]\n"
                 "[set]\n\"case.name\" = \"renamed\"\n"));
  ASSERT_EQ(odd.points.size(), 3u);
  EXPECT_EQ(odd.points[0].folder, "000_odd-name-x");
  EXPECT_EQ(odd.points[0].case_name, "odd name/x");
  EXPECT_EQ(odd.points[0].resolved.name(), "renamed");
  EXPECT_EQ(odd.points[1].folder, "001_tiny_sweep");
  EXPECT_EQ(odd.points[2].folder, "002_tiny_sweep");

  // A point refused in the second case file names that file and that point.
  std::string broken = kTinyCase;
  broken.replace(broken.find("porosity = 0.45"), std::string("porosity = 0.45").size(), "porosity = 1.5");
  std::ofstream(dir_ / "cases" / "broken.toml") << broken;
  const std::string message =
      errorOf("[sweep]\ncases = [\"../cases/tiny.toml\", \"../cases/broken.toml\"]\n[grid]\n\"case.seed\" = [1]\n");
  EXPECT_NE(message.find("point 2 of 2 (001_tiny_sweep_seed=1)"), std::string::npos) << message;
  EXPECT_NE(message.find("broken.toml"), std::string::npos) << message;
  EXPECT_NE(message.find("specimen.porosity"), std::string::npos) << message;
}

TEST_F(SweepTest, MultiCaseBadFormsHaveClearMessages) {
  struct Bad {
    std::string body;
    std::vector<std::string> says;
  };
  const std::vector<Bad> cases = {
      {"[sweep]\ncase = \"../cases/tiny.toml\"\ncases = [\"../cases/tiny.toml\"]\n",
       {"bad.toml:3", "both case (line 2) and cases", "not both"}},
      {"[sweep]\nname = \"n\"\n", {"bad.toml:1", "needs case =", "or cases = ["}},
      {"[sweep]\ncases = []\n", {"bad.toml:2", "sweep.cases is an empty list", "at least one case file"}},
      {"[sweep]\ncases = \"../cases/tiny.toml\"\n",
       {"bad.toml:2", "sweep.cases must be an array of case files", "case = \"...\""}},
      {"[sweep]\ncases = [\"../cases/tiny.toml\", 3]\n",
       {"bad.toml:2", "sweep.cases[1] must be a quoted, non-empty case file path"}},
      {"[sweep]\ncases = [\"\"]\n", {"bad.toml:2", "sweep.cases[0] must be a quoted, non-empty case file path"}},
      {"[sweep]\ncases = [\n  \"../cases/tiny.toml\",\n  \"../cases/nope.toml\",\n]\n",
       {"bad.toml:4", "sweep.cases[1] = \"../cases/nope.toml\": no case file at", "cases/nope.toml",
        "read from the sweep file's folder"}},
      {"[sweep]\ncases = [\"../cases/tiny.toml\",\n  \"../sweeps/../cases/./tiny.toml\"]\n",
       {"bad.toml:3", "sweep.cases[1] = \"../sweeps/../cases/./tiny.toml\"", "already given as sweep.cases[0] (line 2)",
        "name each case file once"}},
      {"[sweep]\ncase = [\"../cases/tiny.toml\"]\n",
       {"bad.toml:2", "sweep.case must be a quoted, non-empty text", "cases = [...]"}},
      {"[sweep]\ncases = [\"../cases/tiny.toml\"]\ncasse = \"x\"\n",
       {"bad.toml:3", "unknown key 'sweep.casse'", "name and case (or cases)"}},
      // The single-case form still needs something to sweep.
      {kHead, {"nothing to sweep", "cases = [...]"}},
  };
  for (const Bad& b : cases) {
    const std::string message = errorOf(b.body);
    ASSERT_FALSE(message.empty()) << "accepted:\n" << b.body;
    for (const std::string& part : b.says) EXPECT_NE(message.find(part), std::string::npos) << message;
  }
}

TEST_F(SweepTest, ListNamesEachPointsOwnCaseFile) {
  writeCase("tiny_b.toml", "tiny_b", 6);
  const fs::path sweep = writeSweep(kTwoCases + "[grid]\n\"material.friction\" = [0.3, 0.5]\n");
  const fs::path out = dir_ / "out";
  const auto commands = listedCommands(dir_, sweep, out);
  const Sweep s = readSweepFile(sweep);
  ASSERT_EQ(commands.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    std::vector<std::string> expected = {fs::canonical(DEM_BINARY).string(),
                                         "run",
                                         (dir_ / "cases" / (k < 2 ? "tiny.toml" : "tiny_b.toml")).string(),
                                         "--out",
                                         (fs::absolute(out) / s.points[k].folder).string(),
                                         "--resume",
                                         "--specimens",
                                         (fs::absolute(out) / "specimens").string(),
                                         "--threads",
                                         "1"};
    for (const std::string& a : s.points[k].assignments()) expected.insert(expected.end(), {"--set", a});
    EXPECT_EQ(commands[k], expected);
  }
  EXPECT_EQ(commands[2][4], (fs::absolute(out) / "002_tiny_b_friction=0.3").string());
}

TEST_F(SweepTest, TwoCaseSweepRunsAndSummarisesBoth) {
  writeCase("tiny_b.toml", "tiny_b", 6);
  const fs::path file = writeSweep(kTwoCases);
  const Sweep s = readSweepFile(file);
  const fs::path out = dir_ / "out";
  std::string log;
  const SweepReport r = run(s, out, &log);
  EXPECT_EQ(r.finished, 2u);
  EXPECT_EQ(r.failed + r.missing, 0u);
  EXPECT_NE(log.find("sweep multi: 2 points of 2 case files into"), std::string::npos) << log;
  EXPECT_NE(log.find("point 1/2 (000_tiny_sweep): running"), std::string::npos) << log;
  EXPECT_NE(log.find("point 2/2 (001_tiny_b): finished in"), std::string::npos) << log;
  // Each point ran its own case file.
  for (const SweepPoint& p : s.points) {
    const ResultFile result = readResultFile(resultPath(out / p.folder));
    EXPECT_EQ(result.meta.case_text, Case::fromFile(p.case_file).resolvedToml()) << p.folder;
  }

  const auto rows = readCsv(out / "summary.csv");
  ASSERT_EQ(rows.size(), 3u);
  const auto& h = rows[0];
  ASSERT_GE(h.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(h.begin(), h.begin() + 5),
            (std::vector<std::string>{"index", "folder", "case", "status", "message"}));
  EXPECT_EQ(rows[1][column(h, "folder")], "000_tiny_sweep");
  EXPECT_EQ(rows[1][column(h, "case")], "tiny_sweep");
  EXPECT_EQ(rows[2][column(h, "folder")], "001_tiny_b");
  EXPECT_EQ(rows[2][column(h, "case")], "tiny_b");
  const std::size_t porosity = column(h, "porosity [-]");
  for (std::size_t k = 1; k <= 2; ++k) {
    EXPECT_EQ(rows[k][column(h, "status")], "finished");
    EXPECT_EQ(rows[k].size(), h.size());
    EXPECT_FALSE(rows[k][porosity].empty());
  }

  const hid_t f = H5Fopen((out / "summary.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(h5StringAttribute(f, "sweep_name"), "multi");
  EXPECT_EQ(H5Aexists(f, "case_file"), 0);
  EXPECT_EQ(h5StringListAttribute(f, "case_files"),
            (std::vector<std::string>{s.case_files[0].string(), s.case_files[1].string()}));
  EXPECT_EQ(h5Numbers(f, "/points/index"), (std::vector<double>{0, 1}));
  EXPECT_EQ(h5Numbers(f, "/points/status_code"), (std::vector<double>{0, 0}));
  EXPECT_EQ(h5Strings(f, "/points_text/folder"), (std::vector<std::string>{"000_tiny_sweep", "001_tiny_b"}));
  EXPECT_EQ(h5Strings(f, "/points_text/case"), (std::vector<std::string>{"tiny_sweep", "tiny_b"}));
  EXPECT_EQ(h5Strings(f, "/points_text/case_file"),
            (std::vector<std::string>{s.case_files[0].string(), s.case_files[1].string()}));
  const auto h5_porosity = h5Numbers(f, "/points/porosity");
  ASSERT_EQ(h5_porosity.size(), 2u);
  EXPECT_EQ(h5_porosity[1], std::stod(rows[2][porosity]));
  H5Fclose(f);

  // --summary-only finds both from the folders alone, the same table.
  const auto before = comparableCsv(out / "summary.csv");
  ASSERT_EQ(shellStatus(dem() + " sweep " + shell(file.string()) + " --out " + shell(out.string()) +
                        " --summary-only > /dev/null 2>&1"),
            0);
  EXPECT_EQ(comparableCsv(out / "summary.csv"), before);
}

// The study's own sweep (scripts/make-paper-cases): all 16 case files, one point each, in the script's order.
TEST_F(SweepTest, QuickFrictionSweepReads) {
  const fs::path file = fs::path(__FILE__).parent_path().parent_path() / "cases" / "quick" / "friction_sweep.toml";
  if (!fs::exists(file)) GTEST_SKIP() << "no " << file;
  const Sweep s = readSweepFile(file);
  EXPECT_EQ(s.name, "friction_sweep");
  EXPECT_EQ(s.swept_keys, (std::vector<std::string>{"material.friction"}));
  ASSERT_EQ(s.points.size(), 4u);
  EXPECT_EQ(s.points[0].case_file.filename(), "cdss_quick.toml");
  EXPECT_EQ(s.points[3].folder, "003_friction=0.55");
}

TEST_F(SweepTest, PaperSweepHasEveryCaseOnce) {
  const fs::path file = fs::path(__FILE__).parent_path().parent_path() / "cases" / "paper" / "sweep.toml";
  if (!fs::exists(file)) GTEST_SKIP() << "no " << file;
  const Sweep s = readSweepFile(file);
  EXPECT_EQ(s.name, "paper");
  EXPECT_TRUE(s.multi_case);
  EXPECT_TRUE(s.swept_keys.empty());
  const std::vector<std::string> names = {"triaxial_300kpa", "triaxial_600kpa", "triaxial_1200kpa", "sdss_25kpa",
                                          "sdss_50kpa",      "sdss_75kpa",      "sdss_100kpa",      "cdss_loose_003",
                                          "cdss_loose_010",  "cdss_loose_030",  "cdss_medium_003",  "cdss_medium_010",
                                          "cdss_medium_030", "cdss_dense_003",  "cdss_dense_010",   "cdss_dense_030"};
  ASSERT_EQ(s.points.size(), names.size());
  for (std::size_t k = 0; k < names.size(); ++k) {
    const SweepPoint& p = s.points[k];
    EXPECT_EQ(p.case_file.filename(), names[k] + ".toml");
    EXPECT_EQ(p.case_name, names[k]);
    EXPECT_EQ(p.resolved.name(), names[k]);
    EXPECT_TRUE(p.assignments().empty());
    std::string index = std::to_string(k);
    EXPECT_EQ(p.folder, std::string(3 - index.size(), '0') + index + "_" + names[k]);
  }
}

}  // namespace
