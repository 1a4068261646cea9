// The timed benchmark configuration (bench/README of the race, the same in
// every peer code): a packing in a box of six frictional plane walls, linear
// springs with Coulomb friction, no damping, no gravity, and the top wall
// moving down at constant speed.
#pragma once

#include "packing_file.h"
#include "system.h"

namespace dem {

struct BenchCaseParams {
  double density = 2500.0;       // kg/m^3
  double stiffness = 7.5e5;      // N/m, kn = ks for sphere-sphere and sphere-wall contacts
  double friction = 0.475;       // Coulomb coefficient, spheres and walls, -
  double top_wall_speed = 0.05;  // m/s, downwards
  double time_step = 2.0e-8;     // s
  double skin = 5.0e-5;          // m
};

// The ready system: particles at rest, walls in place, time step set (which
// also builds the neighbour lists once).
System makeBenchSystem(const Packing& packing, const BenchCaseParams& params = {});

// The same contact law and particles, with no walls and no time step yet: for
// benchmarks that put the spheres in another container.
System makeBenchParticles(const Packing& packing, const BenchCaseParams& params = {});

// Index of the moving top wall (z = zhi) in a bench system's walls().
inline constexpr std::size_t kBenchTopWall = 5;

// 2 x (overlapping sphere-sphere pairs) / N for the present positions. Updates
// the system's force fields (computeForces), not its motion or histories.
double contactsPerParticle(System& system);

}  // namespace dem
