// Runs the timed benchmark configuration and records what the race compares.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace dem {

struct BenchResult {
  std::size_t particles = 0;
  std::uint64_t steps = 0;
  int threads = 0;
  double loop_s = 0.0;  // s, wall-clock time of the step loop
  double contacts_per_particle_start = 0.0;
  double contacts_per_particle_end = 0.0;
  std::uint64_t rebuilds = 0;    // cell searches (candidate list) inside the timed loop
  std::uint64_t refreshes = 0;   // force-list refreshes from the candidates inside the timed loop
  std::size_t memory_bytes = 0;  // System::memoryBytes at the end
  std::vector<std::pair<std::string, std::size_t>> memory_parts;  // the same bytes, by part
  std::string build;

  double bytesPerParticle() const { return static_cast<double>(memory_bytes) / static_cast<double>(particles); }

  double particleStepsPerSecond() const { return static_cast<double>(particles) * static_cast<double>(steps) / loop_s; }
  double nsPerParticleStep() const { return 1e9 / particleStepsPerSecond(); }
};

// Loads the packing, builds the bench case and times `steps` steps on
// `threads` OpenMP threads (set for the whole process).
BenchResult runBench(const std::string& packing_path, std::uint64_t steps, int threads);

// The `name: value` lines of `dem bench`.
std::string formatBenchResult(const BenchResult& r);
nlohmann::json toJson(const BenchResult& r);

}  // namespace dem
