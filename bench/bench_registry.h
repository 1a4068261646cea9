// The benchmark families, each registered by its own file.
#pragma once

#include <cstdint>

namespace dem::bench {

// Particle-steps per timed run: about a second at the speed of the peers, so
// a repetition of any benchmark takes a few seconds at most.
inline constexpr double kParticleStepsPerRun = 1.5e7;

// Iterations of a loop that touches every particle once, for that budget.
std::int64_t iterationsFor(double particles, double cost_in_steps = 1.0, std::int64_t at_least = 5);

void registerStepBenchmarks();
void registerPassBenchmarks();
void registerSweepBenchmarks();
void registerSizeRatioBenchmarks();
void registerForwardingBenchmarks();
void registerRingBenchmarks();
void registerApparatusBenchmarks();
void registerMachineBenchmarks();

}  // namespace dem::bench
