// The generic pair pass: for every slot of the half list, the contact law's
// force on the pair's first particle, written into the slot. Each slot is
// independent, so the loop runs in parallel without locks and vectorises.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "contact_law.h"
#include "pair_list.h"
#include "parallel.h"
#include "particle_store.h"

namespace dem {

namespace detail {

// Raw views of what the pair pass reads and writes.
template <int kHistory>
struct PairKernelView {
  const double *x, *y, *z, *vx, *vy, *vz, *wx, *wy, *wz, *rad, *inv_m;
  const std::int32_t *first, *second;
  double* hist[kHistory];
  PairResult* out;
};

template <class Law>
void pairBlock(const Law law, const PairKernelView<Law::kHistorySize> v, double dt, std::size_t begin,
               std::size_t end) {
  // Locals, so the compiler sees no aliasing between reads and the slot writes.
  const double *x = v.x, *y = v.y, *z = v.z, *vx = v.vx, *vy = v.vy, *vz = v.vz;
  const double *wx = v.wx, *wy = v.wy, *wz = v.wz, *rad = v.rad, *inv_m = v.inv_m;
  const std::int32_t *first = v.first, *second = v.second;
  PairResult* out = v.out;
  // History columns as separate locals (an array of pointers blocks vectorisation).
  static_assert(Law::kHistorySize == 3, "the pair kernel unpacks three history columns");
  double *h0 = v.hist[0], *h1 = v.hist[1], *h2 = v.hist[2];

#pragma GCC ivdep
  for (std::size_t k = begin; k < end; ++k) {
    const std::size_t i = static_cast<std::size_t>(first[k]);
    const std::size_t j = static_cast<std::size_t>(second[k]);
    const Eigen::Vector3d d(x[j] - x[i], y[j] - y[i], z[j] - z[i]);
    const double dist = d.norm();
    // Coincident centres have no normal: the force along it is then zero.
    const Eigen::Vector3d n = d * (dist > 0.0 ? 1.0 / dist : 0.0);
    const Eigen::Vector3d wi(wx[i], wy[i], wz[i]);
    const Eigen::Vector3d wj(wx[j], wy[j], wz[j]);
    const Eigen::Vector3d spin = rad[i] * wi + rad[j] * wj;
    ContactPoint c;
    c.normal = n;
    c.overlap = rad[i] + rad[j] - dist;
    c.rel_velocity = Eigen::Vector3d(vx[j] - vx[i], vy[j] - vy[i], vz[j] - vz[i]) - spin.cross(n);
    c.radius_i = rad[i];
    c.radius_j = rad[j];
    c.effective_mass = 1.0 / (inv_m[i] + inv_m[j]);

    typename Law::History h(h0[k], h1[k], h2[k]);
    const Eigen::Vector3d f = law.pairForce(c, dt, h);
    h0[k] = h[0];
    h1[k] = h[1];
    h2[k] = h[2];
    const Eigen::Vector3d a = n.cross(f);
    out[k].force[0] = f.x();
    out[k].force[1] = f.y();
    out[k].force[2] = f.z();
    out[k].arm[0] = a.x();
    out[k].arm[1] = a.y();
    out[k].arm[2] = a.z();
  }
}

}  // namespace detail

// `loop`, when given, splits the slots between the threads as it learnt from its last runs.
template <class Law>
void computePairForces(const Law& law, const ParticleStore& p, PairList& list, double dt, SteadyLoop* loop = nullptr) {
  detail::PairKernelView<Law::kHistorySize> v{};
  v.x = p.pos(0), v.y = p.pos(1), v.z = p.pos(2);
  v.vx = p.vel(0), v.vy = p.vel(1), v.vz = p.vel(2);
  v.wx = p.angVel(0), v.wy = p.angVel(1), v.wz = p.angVel(2);
  v.rad = p.radius(), v.inv_m = p.invMass();
  v.first = list.first.data(), v.second = list.second.data();
  for (int q = 0; q < Law::kHistorySize; ++q) v.hist[q] = list.history[static_cast<std::size_t>(q)].data();
  v.out = list.result.data();
  // Each block gets its own copy of the law: its parameters are then
  // provably unchanged by the slot writes, and its branches hoist.
  const auto block = [&law, &v, dt](std::size_t begin, std::size_t end) { detail::pairBlock(law, v, dt, begin, end); };
  if (loop) {
    forEachBlock(list.size(), loop->split, block);
  } else {
    forEachBlock(list.size(), block);
  }
}

}  // namespace dem
