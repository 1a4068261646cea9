// A full step in each of the study's apparatus, on a specimen its case
// prepared: the triaxial cell (two platens and a lateral cylinder, 9.375 mm
// across, consolidated to 300 kPa) and the NGI device (two caps and 14 rings,
// 15 x 3.75 mm, consolidated to 100 kPa), read from bench/packings/specimen_*.txt
// (scripts/export-specimen). The walls stand where the case had them (the
// bottom at z = 0, the NGI rings at 7.5 mm) or where its spheres end (the top,
// and the triaxial cell's servo-controlled lateral wall, without their
// overlaps), so the cost of the walls (a quarter to a third of the spheres
// near one, several rings for each sphere beside the stack) is timed as a case
// pays it. The top platen descends as in the race deck, and the rings shear
// (top ring fastest).
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "apparatus.h"
#include "bench_case.h"
#include "bench_registry.h"
#include "bench_support.h"
#include "packing_file.h"

namespace dem::bench {
namespace {

enum class Apparatus { Triaxial, Ngi };

// bench/packings/specimen_<name>.txt, read once per process. Its case stood
// the apparatus on z = 0 with its axis at x = y = 0, as apparatus.h builds it.
const Packing& cachedSpecimen(Apparatus a) {
  static std::mutex mutex;
  static std::map<Apparatus, std::unique_ptr<Packing>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[a];
  if (!slot) {
    const std::string name = a == Apparatus::Triaxial ? "triaxial" : "ngi";
    slot = std::make_unique<Packing>(readPackingFile(packingsFolder() + "/specimen_" + name + ".txt"));
  }
  return *slot;
}

System apparatusSystem(Apparatus a) {
  const BenchCaseParams params;
  const Packing& specimen = cachedSpecimen(a);
  const double radius = specimen.box.hi.x(), height = specimen.box.hi.z();  // m, the walls' places
  System system = makeBenchParticles(specimen, params);
  const WallMaterial rough{params.stiffness, params.friction}, smooth{params.stiffness, 0.0};
  if (a == Apparatus::Triaxial) {
    const TriaxialCell cell = TriaxialCell::build(system, radius, height, rough, smooth);
    system.walls()[cell.top].velocity = Eigen::Vector3d(0.0, 0.0, -params.top_wall_speed);
  } else {
    // The rings keep the heights the device gives them (3.75 mm / 14); the
    // top cap rests where consolidation left it.
    const NgiStack stack = NgiStack::build(system, radius, 3.75e-3, 14, rough, smooth);
    system.walls()[stack.top].origin.z() = height;
    const double top_speed = params.top_wall_speed;  // m/s, horizontal, of the top ring and cap
    for (std::size_t k = 0; k < stack.rings.size(); ++k)
      system.walls()[stack.rings[k]].velocity =
          Eigen::Vector3d(top_speed * static_cast<double>(k + 1) / static_cast<double>(stack.rings.size()), 0, 0);
    system.walls()[stack.top].velocity = Eigen::Vector3d(top_speed, 0.0, -params.top_wall_speed);
  }
  system.setTimeStep(params.time_step);
  return system;
}

void apparatusBenchmark(benchmark::State& state, Apparatus a, std::int64_t threads) {
  useThreads(threads);
  System system = apparatusSystem(a);
  const double loop_s = timedLoop(state, [&] { system.step(); });
  setParticleCounters(state, system.particles().size(), loop_s);
  state.counters["wall_candidates"] = static_cast<double>(system.wallCandidates().size());
  state.counters["wall_contacts"] = static_cast<double>(system.wallContacts().size());
  setListCounters(state, system);
}

}  // namespace

void registerApparatusBenchmarks() {
  for (const auto& [name, a] : {std::pair{"triaxial", Apparatus::Triaxial}, std::pair{"ngi", Apparatus::Ngi}})
    for (std::int64_t threads : {1, 2}) {
      const double particles = a == Apparatus::Triaxial ? 24000.0 : 12000.0;  // about, for the iteration budget
      benchmark::RegisterBenchmark(("apparatus/" + std::string(name) + "/omp:" + std::to_string(threads)).c_str(),
                                   apparatusBenchmark, a, threads)
          ->Iterations(iterationsFor(particles))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
    }
}

}  // namespace dem::bench
