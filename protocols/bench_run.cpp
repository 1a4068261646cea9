#include "bench_run.h"

#include <omp.h>

#include <chrono>
#include <cstdio>

#include "bench_case.h"
#include "build_info.h"
#include "packing_file.h"

namespace dem {

BenchResult runBench(const std::string& packing_path, std::uint64_t steps, int threads) {
  omp_set_num_threads(threads);
  const Packing packing = readPackingFile(packing_path);
  System system = makeBenchSystem(packing);

  BenchResult r;
  r.particles = system.particles().size();
  r.steps = steps;
  r.threads = threads;
  r.build = buildDescription();
  r.contacts_per_particle_start = contactsPerParticle(system);

  // The first neighbour build (and the first touch of every array) happens
  // above; the timed loop holds only steps, as in the peers' "Loop time".
  system.updateNeighbours();
  const std::uint64_t rebuilds_before = system.rebuildCount(), refreshes_before = system.refreshCount();
  const auto t0 = std::chrono::steady_clock::now();
  system.run(steps);  // in waves where System::run may (step_wave.h): the same bits
  const auto t1 = std::chrono::steady_clock::now();
  r.loop_s = std::chrono::duration<double>(t1 - t0).count();
  r.rebuilds = system.rebuildCount() - rebuilds_before;
  r.refreshes = system.refreshCount() - refreshes_before;

  r.contacts_per_particle_end = contactsPerParticle(system);
  r.memory_bytes = system.memoryBytes();
  for (const MemoryPart& part : system.memoryBreakdown()) r.memory_parts.emplace_back(part.what, part.bytes);
  return r;
}

std::string formatBenchResult(const BenchResult& r) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "particles: %zu\nsteps: %llu\nthreads: %d\nloop_s: %.4f\nparticle_steps_per_s: %.4e\n"
                "ns_per_particle_step: %.3f\ncontacts_per_particle_start: %.4f\ncontacts_per_particle_end: %.4f\n"
                "rebuilds: %llu\nrefreshes: %llu\nbytes_per_particle: %.1f\nbuild: %s\n",
                r.particles, static_cast<unsigned long long>(r.steps), r.threads, r.loop_s, r.particleStepsPerSecond(),
                r.nsPerParticleStep(), r.contacts_per_particle_start, r.contacts_per_particle_end,
                static_cast<unsigned long long>(r.rebuilds), static_cast<unsigned long long>(r.refreshes),
                r.bytesPerParticle(), r.build.c_str());
  std::string text = buf;
  // Where the bytes go: one line per part, per particle.
  for (const auto& [what, bytes] : r.memory_parts) {
    std::snprintf(buf, sizeof buf, "bytes_per_particle_%s: %.1f\n", what.c_str(),
                  static_cast<double>(bytes) / static_cast<double>(r.particles));
    text += buf;
  }
  return text;
}

namespace {
nlohmann::json memoryParts(const BenchResult& r) {
  nlohmann::json parts = nlohmann::json::object();
  for (const auto& [what, bytes] : r.memory_parts) parts[what] = bytes;
  return parts;
}
}  // namespace

nlohmann::json toJson(const BenchResult& r) {
  return {{"particles", r.particles},
          {"steps", r.steps},
          {"threads", r.threads},
          {"loop_s", r.loop_s},
          {"particle_steps_per_s", r.particleStepsPerSecond()},
          {"ns_per_particle_step", r.nsPerParticleStep()},
          {"contacts_per_particle_start", r.contacts_per_particle_start},
          {"contacts_per_particle_end", r.contacts_per_particle_end},
          {"rebuilds", r.rebuilds},
          {"refreshes", r.refreshes},
          {"bytes_per_particle", r.bytesPerParticle()},
          {"memory_bytes_by_part", memoryParts(r)},
          {"build", r.build}};
}

}  // namespace dem
