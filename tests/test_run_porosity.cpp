// Porosity control of `dem run` on a quick NGI specimen (about 1700 spheres):
// grown and consolidated dense, then loosened by deleting random spheres and
// reconsolidated until the porosity at the consolidation stress is the
// target within 0.002 (the study's way for its loose specimen).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "results_file.h"

namespace fs = std::filesystem;
using namespace dem;

namespace {

const char* const kQuickCase = R"(
[case]
name = "porosity_control"
test = "cyclic_simple_shear"
seed = 5

[material]
radius_min = "0.1 mm"
radius_max = "0.15 mm"
friction = 0.5

[apparatus]
diameter = "4 mm"
height = "2 mm"
rings = 5

[specimen]
porosity = 0.44
generation_porosity = 0.42
porosity_control = "deletion"
porosity_rounds = 8
round_unbalanced_ratio = 0.05
growth_friction = 0
consolidation_friction = 0.05
growth_stages = 10
max_settle_steps = 2000

[numerics]
max_inertial_number = 3e-3

[consolidation]
stress = "100 kPa"
unbalanced_ratio = 0.02
# What this tests does not depend on sigma_v0: accept whatever stress the
# tiny loose specimen comes to rest at when its caps are held (often far below
# the target: it creeps at this relaxed ratio).
hold_tolerance = "100 %"
hold_drift = 1e-3

[cyclic]
strain_amplitude = "0.1 %"
max_cycles = 1
)";

double summaryValue(const ResultFile& r, const std::string& name) {
  for (const Scalar& s : r.summary)
    if (s.name == name) return s.value;
  ADD_FAILURE() << "no summary value " << name;
  return 0.0;
}

}  // namespace

TEST(RunPorosity, DeletionMeetsTheTargetAtTheConsolidationStress) {
  const fs::path dir = fs::path(DEM_TEST_OUTPUT_DIR) / "run_porosity";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "case.toml") << kQuickCase;
  const std::string cmd = std::string("OMP_WAIT_POLICY=PASSIVE '") + DEM_BINARY + "' run '" +
                          (dir / "case.toml").string() + "' --out '" + (dir / "out").string() + "' 2>'" +
                          (dir / "log.txt").string() + "' >/dev/null";
  const int status = std::system(cmd.c_str());
  std::stringstream log;
  log << std::ifstream(dir / "log.txt").rdbuf();
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log.str();
  const ResultFile r = readResultFile(dir / "out" / "result.h5");
  EXPECT_NEAR(summaryValue(r, "porosity"), 0.44, 0.002) << log.str();
  EXPECT_GT(summaryValue(r, "particles_deleted"), 0.0) << "the dense specimen needs loosening";
  EXPECT_LT(summaryValue(r, "porosity_generated"), 0.44 - 0.01);
  // The preparation table records each consolidation: the first, one per
  // deletion, the final one; their steps add up to the consolidation's.
  bool found = false;
  for (const Table& t : r.tables) {
    if (t.name != "preparation") continue;
    found = true;
    EXPECT_GE(t.columns.front().values.size(), 3u);
    for (const Column& c : t.columns) {
      if (c.name != "steps") continue;
      double total = 0.0;
      for (double v : c.values) {
        EXPECT_GT(v, 0.0);
        total += v;
      }
      EXPECT_EQ(total, summaryValue(r, "steps_consolidation"));
    }
  }
  EXPECT_TRUE(found);
}

// Every quick case in cases/quick/ runs to a complete result that reports the
// specimen (N, porosity, coordination, fabric) and the test's own metrics.
// One test per case, so ctest runs them side by side.
struct QuickCase {
  std::string name;    // cases/quick/<name>.toml
  std::string metric;  // a summary value the lab test itself reports
};

// Printed by gtest as the case's name, not its bytes.
void PrintTo(const QuickCase& q, std::ostream* os) { *os << q.name; }

class RunQuickCases : public ::testing::TestWithParam<QuickCase> {};

TEST_P(RunQuickCases, RunsToACompleteResult) {
  const QuickCase& q = GetParam();
  const fs::path dir = fs::path(DEM_TEST_OUTPUT_DIR) / "quick_cases" / q.name;
  fs::remove_all(dir);
  const fs::path case_file = fs::path(DEM_SOURCE_DIR) / "cases" / "quick" / (q.name + ".toml");
  const std::string cmd = std::string("OMP_WAIT_POLICY=PASSIVE '") + DEM_BINARY + "' run '" + case_file.string() +
                          "' --out '" + dir.string() + "' 2>/dev/null >/dev/null";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const ResultFile r = readResultFile(dir / "result.h5");
  EXPECT_GT(summaryValue(r, "particles"), 300.0);
  EXPECT_GT(summaryValue(r, "coordination"), 3.0);
  // The fabric tensor's trace is 1 by definition.
  EXPECT_NEAR(summaryValue(r, "fabric_xx") + summaryValue(r, "fabric_yy") + summaryValue(r, "fabric_zz"), 1.0, 1e-9);
  EXPECT_GT(summaryValue(r, q.metric), 0.0);
}

INSTANTIATE_TEST_SUITE_P(EachCase, RunQuickCases,
                         ::testing::Values(QuickCase{"cdss_quick", "ue_1"},
                                           QuickCase{"sdss_quick", "peak_shear_stress"},
                                           QuickCase{"triaxial_quick", "peak_deviator_stress"}),
                         [](const ::testing::TestParamInfo<QuickCase>& param) { return param.param.name; });
