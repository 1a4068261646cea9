// A full step in each of the study's apparatus, at its size: the triaxial cell
// (two platens and a lateral cylinder, 9.375 x 18.75 mm) and the NGI device (two
// caps and 14 rings, 15 x 3.75 mm). The specimen is cut from the tiled 30k
// packing, so its structure is that of a real packing; the top platen descends
// as in the race deck, and the rings shear (top ring fastest), so the cost of
// the curved walls and of the ring stack's one contact per sphere is timed.
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "apparatus.h"
#include "bench_case.h"
#include "bench_registry.h"
#include "bench_support.h"
#include "tiled_packing.h"

namespace dem::bench {
namespace {

enum class Apparatus { Triaxial, Ngi };

struct ApparatusSize {
  double radius, height;  // m
};

ApparatusSize sizeOf(Apparatus a) {
  return a == Apparatus::Triaxial ? ApparatusSize{9.375e-3 / 2, 18.75e-3} : ApparatusSize{15e-3 / 2, 3.75e-3};
}

// The spheres of a tiled packing lying wholly inside the apparatus, moved so
// that it stands on z = 0 with its axis at x = y = 0 (as apparatus.h builds it).
Packing specimenPacking(Apparatus a) {
  const ApparatusSize size = sizeOf(a);
  const Packing& source = benchPacking(30000);
  const double source_side = source.box.hi.x() - source.box.lo.x();
  // A cube 1 mm larger than the apparatus's larger extent (its height for the
  // triaxial cell, its diameter for the NGI device).
  const double cube = std::max(2.0 * size.radius, size.height) + 1e-3;
  const double scale = cube / source_side;
  const Packing tiled = tiledPacking(source, static_cast<std::size_t>(30000.0 * scale * scale * scale * 1.05));
  const Eigen::Vector3d shift(-(tiled.box.lo.x() + tiled.box.hi.x()) / 2, -(tiled.box.lo.y() + tiled.box.hi.y()) / 2,
                              -tiled.box.lo.z());
  Packing specimen;
  specimen.box.lo = Eigen::Vector3d(-size.radius, -size.radius, 0.0);
  specimen.box.hi = Eigen::Vector3d(size.radius, size.radius, size.height);
  for (Sphere s : tiled.spheres) {
    s.centre += shift;
    const double rho = std::hypot(s.centre.x(), s.centre.y());
    if (rho + s.radius <= size.radius && s.centre.z() >= s.radius && s.centre.z() + s.radius <= size.height)
      specimen.spheres.push_back(s);
  }
  return specimen;
}

const Packing& cachedSpecimen(Apparatus a) {
  static std::mutex mutex;
  static std::map<Apparatus, std::unique_ptr<Packing>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[a];
  if (!slot) slot = std::make_unique<Packing>(specimenPacking(a));
  return *slot;
}

System apparatusSystem(Apparatus a) {
  const BenchCaseParams params;
  const ApparatusSize size = sizeOf(a);
  System system = makeBenchParticles(cachedSpecimen(a), params);
  const WallMaterial rough{params.stiffness, params.friction}, smooth{params.stiffness, 0.0};
  if (a == Apparatus::Triaxial) {
    const TriaxialCell cell = TriaxialCell::build(system, size.radius, size.height, rough, smooth);
    system.walls()[cell.top].velocity = Eigen::Vector3d(0.0, 0.0, -params.top_wall_speed);
  } else {
    const NgiStack stack = NgiStack::build(system, size.radius, size.height, 14, rough, smooth);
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
  state.counters["wall_candidates"] = static_cast<double>(system.wallContacts().size());
  state.counters["rebuilds"] = static_cast<double>(system.rebuildCount() - 1);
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
