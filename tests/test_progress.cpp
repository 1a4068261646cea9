// The progress line: rates and the ETA count only the steps this process ran,
// not those a resumed phase had done before its checkpoint.
#include <gtest/gtest.h>

#include <chrono>
#include <sstream>
#include <string>
#include <thread>

#include "progress.h"

using namespace dem;

namespace {
double numberBefore(const std::string& line, const std::string& unit) {
  const std::size_t end = line.find(" " + unit);
  EXPECT_NE(end, std::string::npos) << line;
  const std::size_t start = line.rfind(' ', end - 1) + 1;
  return std::stod(line.substr(start, end - start));
}
}  // namespace

TEST(Progress, AResumedPhaseCountsOnlyTheStepsRunSinceTheResume) {
  std::ostringstream out;
  ProgressReporter progress(out, false, 0.0);
  // A shear resumed at step 1,000,000, half done; 1,000 more steps in at least 50 ms.
  progress.beginPhase("shear", 10, 1'000'000, 0.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  progress.update(1'001'000, 0.51, {"ue", 3.0, "%"}, true);
  const std::string line = out.str();
  EXPECT_NE(line.find("step 1001000"), std::string::npos) << line;
  EXPECT_LE(numberBefore(line, "steps/s"), 1000 / 0.05) << line;  // counting all steps would give >= 1e6/s
  // 1 % done in >= 50 ms leaves 49 % in >= 2.45 s.
  EXPECT_NE(line.find("ETA"), std::string::npos) << line;
  EXPECT_EQ(line.find("ETA 0 s"), std::string::npos) << line;
}
