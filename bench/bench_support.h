// Shared set-up of the benchmark suite: the packings, the bench system, the
// thread count, and the throughput counters every benchmark reports.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "packing_file.h"
#include "system.h"

namespace dem::bench {

// bench/packings (the folder can be moved with $DEM_PACKINGS).
std::string packingsFolder();
// bench/packings/packing_<n>.txt.
std::string packingPath(std::int64_t n);
// Each packing is read once per process.
const Packing& benchPacking(std::int64_t n);
// About n spheres tiled from the 30k packing (the size sweep's), made once per process.
const Packing& sweepPacking(std::int64_t n);
// The sizes of the sweep, 2k to 1M.
inline constexpr std::int64_t kSweepSizes[] = {2000, 8000, 32000, 128000, 512000, 1000000};

// Sets the OpenMP thread count; Google Benchmark's own threads stay at 1.
void useThreads(std::int64_t threads);

// A bench system that has run `warmup_steps` steps, so velocities and
// histories are those of a running packing rather than of rest. It steps as
// a simulation does between its measurements: no one reads a step's pair
// forces (System::PairForces::WhenAsked; up to 65,536 particles its steps
// keep them anyway).
System warmedUpSystem(const Packing& packing, int warmup_steps);

// Steps `a` and `b` in turn (a, b, b, a) in each benchmark iteration, each
// step timed; the iterations in which either updated its lists during a
// timed span are left out. In pairs because on these VMs a step's cost
// drifts by up to a factor of two within minutes (bench_size_ratio.cpp).
struct PairedSteps {
  std::vector<double> ns_a, ns_b;  // each used iteration's ns per particle-step
  std::vector<double> ratio;       // b's over a's
};
PairedSteps stepInPairs(benchmark::State& state, System& a, System& b);
// Sets the counters `ratio_name` (the median ratio), `ns_a` and `ns_b` (the
// medians of each side's ns per particle-step), `used` and `particles`;
// false, and the benchmark skipped with an error, when no iteration was used.
bool setPairedCounters(benchmark::State& state, const PairedSteps& paired, double particles, const char* ratio_name,
                       const char* ns_a, const char* ns_b);

// The wall-clock time body() takes, s.
template <class Body>
double secondsOf(Body&& body) {
  const auto t0 = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The median of v (of an even count, the mean of the middle two).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// Runs body() once untimed (its time, s, to *first_s if given), then once per
// benchmark iteration, and returns the loop's wall-clock time, s (the same
// span Google Benchmark times, for counters it cannot express: an inverted
// rate would print with a unit of seconds). The untimed run keeps a new
// system's first step out of the figure: that step also does what a run does
// once, or once a new force list (the far results to forward found, the
// rings' and buffers' fresh pages touched): at 1M on one thread 90-94 ms
// against 37 for the next (the sweep's first_step_ms), which in the 15 steps
// the sweep times there would add a tenth.
template <class Body>
double timedLoop(benchmark::State& state, Body&& body, double* first_s = nullptr) {
  const double first = secondsOf(body);
  if (first_s) *first_s = first;
  return secondsOf([&] {
    for (auto _ : state) body();
  });
}

// particles, particle_steps_per_s and ns_per_particle_step over a timed loop
// of loop_s seconds in which one iteration touches every particle once.
// `steps_per_iteration`: steps each iteration runs (System::run of a wave).
void setParticleCounters(benchmark::State& state, std::size_t particles, double loop_s,
                         std::int64_t steps_per_iteration = 1);

// rebuilds (cell searches after the first), refreshes of the force list, and
// measures_per_step, the share of steps that measured the displacement since
// the refresh instead of bounding it (displacement_watch.h), over the
// system's life.
void setListCounters(benchmark::State& state, const System& system);

}  // namespace dem::bench
