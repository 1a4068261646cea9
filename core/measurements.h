// Measurements of the packing, from the forces of the last step and the
// current positions. Stresses are compression-positive (soil mechanics).
#pragma once

#include <Eigen/Core>

#include "region.h"
#include "system.h"

namespace dem {

// Throws std::logic_error, naming the remedies, unless the lists are current
// and the force list holds the last step's pair forces (System::PairForces):
// the check of every measurement below that reads them.
void requirePairForces(const System& system);

// Love-Weber average stress of the particles whose centres lie in the region:
// sigma = -(1/V) sum_p sum_c (x_c - x_p) (x) f_c, over every pair and wall
// contact of those particles (Pa, compression positive).
Eigen::Matrix3d averageStress(const System& system, const Region& region);

// 1 - (solid volume inside the region) / (region volume). Spheres cut by the
// region boundary count by the part inside, found by quadrature.
double porosity(const System& system, const Region& region);

namespace detail {
// The fraction of a sphere's volume inside the region, as porosity counts it:
// by a midpoint rule on a kInsideLattice^3 lattice over the sphere's bounding
// cube (exact for spheres wholly in or out). latticeInsideFraction always
// runs the lattice; insideFraction skips it where every lattice point lies on
// one side of the boundary (the same value). Declared here for the tests.
inline constexpr int kInsideLattice = 24;
double latticeInsideFraction(const Region& region, const Eigen::Vector3d& centre, double radius);
double insideFraction(const Region& region, const Eigen::Vector3d& centre, double radius);
}  // namespace detail

struct Coordination {
  double mean = 0.0;              // 2 C / N, pair contacts only
  double mechanical = 0.0;        // Thornton (2000): (2C + Cw - N1) / (N - N0 - N1), rattlers excluded
  std::size_t contacts = 0;       // particle-particle contacts carrying force
  std::size_t wall_contacts = 0;  // particle-wall contacts carrying force
  std::size_t rattlers = 0;       // particles with fewer than 2 contacts (N0 + N1)
};
Coordination coordination(const System& system);

// Fabric tensor of the pair contacts carrying force: (1/C) sum n (x) n, -.
// Its trace is 1; an isotropic packing has 1/3 on the diagonal.
Eigen::Matrix3d fabricTensor(const System& system);

// 1/2 m v^2 + 1/2 I w^2 with the scaled (dynamic) masses, J.
double kineticEnergy(const System& system);

// PFC's equilibrium measure: mean unbalanced force on a particle over the mean
// contact force magnitude (pair and wall contacts), -. Zero without contacts.
double unbalancedForceRatio(const System& system);

// The net force on particle i (N) at the last force evaluation, before local
// damping: gravity, its pair contacts and its wall contacts, summed as the
// step summed them, so it has the step's bits. A rebuild since (which
// reorders the particles and so the sums) keeps it only to rounding. Requires
// current neighbour lists.
Eigen::Vector3d netForce(const System& system, std::size_t i);
// The torque on particle i from its pair contacts (N m) at the last force
// evaluation; wall contacts are not included (their normals are not kept).
Eigen::Vector3d pairTorque(const System& system, std::size_t i);

}  // namespace dem
