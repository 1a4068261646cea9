// dem_bench: Google Benchmark suite of the engine on the race configuration.
// Every result file records the commit and flags of the build it measured.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "bench_registry.h"
#include "build_info.h"

namespace dem::bench {

std::int64_t iterationsFor(double particles, double cost_in_steps, std::int64_t at_least) {
  const double iterations = kParticleStepsPerRun / (particles * cost_in_steps);
  return std::max(at_least, static_cast<std::int64_t>(std::llround(iterations)));
}

}  // namespace dem::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("dem_git_commit", dem::gitCommit());
  benchmark::AddCustomContext("dem_build_flags", dem::buildFlags());
  benchmark::AddCustomContext("dem_build", dem::buildDescription());
  dem::bench::registerStepBenchmarks();
  dem::bench::registerPassBenchmarks();
  dem::bench::registerSweepBenchmarks();
  dem::bench::registerSizeRatioBenchmarks();
  dem::bench::registerForwardingBenchmarks();
  dem::bench::registerRingBenchmarks();
  dem::bench::registerApparatusBenchmarks();
  dem::bench::registerMachineBenchmarks();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
