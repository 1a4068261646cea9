// The per-particle pass of a step, one write per particle: gather the pair
// forces of its slots in a fixed order, add body and wall forces, apply local
// damping, and advance velocity and position (leapfrog: v(t+dt/2), x(t+dt)).
#pragma once

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "contact_law.h"
#include "integrator.h"
#include "pair_list.h"
#include "parallel.h"
#include "particle_store.h"
#include "record_math.h"
#include "wall_contact_list.h"
#include "walls.h"

namespace dem {

// Where the particles were when the neighbour lists were built: at the cell
// search (m), and at the last force-list build as an offset from there (m).
// The offset is single precision: it is below half the skin, so it is exact
// to 2^-25 skin, and it saves 12 bytes a particle.
struct BuildPositions {
  AlignedVector<double> search[3];
  AlignedVector<float> refresh_offset[3];

  // Rounding bound of the offsets as a fraction of the skin.
  static constexpr double kOffsetRounding = 0x1p-24;

  // Both at the present positions (a cell search).
  void reset(const ParticleStore& p) {
    const std::size_t n = p.size();
    for (int c = 0; c < 3; ++c) {
      const Lane<const double> x = p.pos(c);
      search[c].resize(n);
      for (std::size_t i = 0; i < n; ++i) search[c][i] = x[i];
      refresh_offset[c].assign(n, 0.0f);
    }
  }
};

namespace detail {

// Raw views of what the particle pass reads and writes.
struct ParticleKernelView {
  double *pos, *vel, *spin;  // records (lane.h): (x, y, z, r), (vx, vy, vz, 1/m), (wx, wy, wz, 1/I)
  const double *mass, *sx, *sy, *sz;
  const float *ox, *oy, *oz;
  const std::uint32_t* flags;
  SlotView slots;
};

// Particles per gather-and-advance chunk: small enough that their forces
// stay in L1 between the two loops.
inline constexpr std::size_t kChunkSize = 128;

// The force (N) and torque (N m) of one chunk of particles, from the gather
// to the integration, instead of six columns written and read back through
// memory at every step.
// Records as the particle's own (lane.h), the fourth lane zero, so that
// the integration works on whole records.
struct BlockForces {
  alignas(64) double force[kRecordWidth * kChunkSize];
  alignas(64) double torque[kRecordWidth * kChunkSize];
};

template <int kHistorySize>
bool holdsHistory(const WallContactList& wc, std::size_t e) {
  for (int q = 0; q < kHistorySize; ++q)
    if (wc.history[static_cast<std::size_t>(q)][e] != 0.0) return true;
  return false;
}

// A ring stack is one surface: when the ring a sphere touches changes, the
// tangential spring goes with it (the law turns it into the new tangent plane)
// instead of starting again from zero at every ring junction. gaps[a] is the
// contact gap of the row's entry a.
template <int kHistorySize>
void handStackHistoryOn(std::span<const Wall> walls, WallContactList& wc, std::size_t i, std::span<const WallGap> gaps,
                        double ri) {
  const std::span<const std::int32_t> row = wc.row(i);
  const std::size_t first = static_cast<std::size_t>(wc.row_start[i]);
  for (std::size_t a = 0; a < row.size(); ++a) {
    const std::size_t from = first + a;
    const Wall& wall = walls[static_cast<std::size_t>(row[a])];
    if (wall.stack < 0 || !holdsHistory<kHistorySize>(wc, from)) continue;
    if (gaps[a].applies && gaps[a].distance < ri) continue;
    for (std::size_t b = 0; b < row.size(); ++b) {
      const std::size_t to = first + b;
      if (b == a || walls[static_cast<std::size_t>(row[b])].stack != wall.stack) continue;
      if (!gaps[b].applies || gaps[b].distance >= ri || holdsHistory<kHistorySize>(wc, to)) continue;
      for (int q = 0; q < kHistorySize; ++q) {
        auto& column = wc.history[static_cast<std::size_t>(q)];
        column[to] = column[from];
        column[from] = 0.0;
      }
      break;
    }
  }
}

// Wall contacts of particle i: adds their force and torque, and records what
// each contact does to its wall. Kept out of line: most particles touch no wall.
template <class Law>
[[gnu::noinline]] void addWallContacts(const Law& law, std::span<const Wall> walls, WallContactList& wc, std::size_t i,
                                       const Eigen::Vector3d& xi, const Eigen::Vector3d& vi, const Eigen::Vector3d& wi,
                                       double ri, double inv_mi, double dt, Eigen::Vector3d& f, Eigen::Vector3d& t) {
  const std::span<const std::int32_t> row = wc.row(i);
  // Each wall's gap once: a ring's contact gap depends on the other rings of
  // its stack. Most rows hold one wall, whose gap is its own.
  WallGap single;
  std::span<WallGap> gaps(&single, 1);
  if (row.size() == 1) {
    single = wallGap(walls[static_cast<std::size_t>(row[0])], xi, ri, 0.0);
  } else {
    static thread_local std::vector<WallGap> several;
    several.resize(std::max(several.size(), row.size()));
    gaps = std::span<WallGap>(several.data(), row.size());
    contactGaps(walls, row, xi, ri, gaps);
    handStackHistoryOn<Law::kHistorySize>(walls, wc, i, gaps, ri);
  }
  const std::size_t first = static_cast<std::size_t>(wc.row_start[i]);
  for (std::size_t a = 0; a < row.size(); ++a) {
    const std::size_t e = first + a;
    const Wall& wall = walls[static_cast<std::size_t>(row[a])];
    const WallGap& gap = gaps[a];
    if (!gap.applies || gap.distance >= ri) {
      // A candidate within the skin but not touching: no force, history forgotten.
      for (int q = 0; q < Law::kHistorySize; ++q) wc.history[static_cast<std::size_t>(q)][e] = 0.0;
      for (int q = 0; q < 3; ++q) wc.force[q][e] = wc.moment[q][e] = 0.0;
      wc.stiffness[e] = wc.normal_force[e] = 0.0;
      continue;
    }
    ContactPoint c;
    c.normal = gap.normal;
    c.overlap = ri - gap.distance;
    c.rel_velocity = gap.surface_velocity - vi - ri * wi.cross(gap.normal);
    c.radius_i = ri;
    c.radius_j = 0.0;
    c.effective_mass = 1.0 / inv_mi;
    typename Law::History h;
    for (int q = 0; q < Law::kHistorySize; ++q) h[q] = wc.history[static_cast<std::size_t>(q)][e];
    const Eigen::Vector3d fw = law.wallForce(c, wall.stiffness, wall.friction, dt, h);
    for (int q = 0; q < Law::kHistorySize; ++q) wc.history[static_cast<std::size_t>(q)][e] = h[q];
    f += fw;
    t += ri * gap.normal.cross(fw);
    const Eigen::Vector3d contact = xi + gap.distance * gap.normal;
    const Eigen::Vector3d moment = (contact - wall.origin).cross(-fw);
    for (int q = 0; q < 3; ++q) {
      wc.force[q][e] = -fw[q];
      wc.moment[q][e] = moment[q];
    }
    wc.stiffness[e] = law.wallNormalStiffness(ri, wall.stiffness);
    wc.normal_force[e] = -fw.dot(gap.normal);  // the wall is pushed along n, away from the sphere
  }
}

// Gathers the force and torque on every particle of [begin, end), at most
// kChunkSize, from its pair slots (in a fixed order) and its wall contacts,
// into `out` (index i - begin). Scalar: the rows have different lengths.
template <class Law>
void gatherForces(const Law& law, const MotionParams& motion, std::span<const Wall> walls, WallContactList& wc,
                  const ParticleKernelView& v, std::size_t begin, std::size_t end, BlockForces& out) {
  // Locals, so that the stores to `out` cannot be taken to change them.
  const SlotView slots = v.slots;
  const double *mass = v.mass, *pos = v.pos;
  const std::int32_t* wall_row = wc.row_start.data();
  const double gx = motion.gravity.x(), gy = motion.gravity.y(), gz = motion.gravity.z();

  for (std::size_t i = begin; i < end; ++i) {
    double fs[3] = {mass[i] * gx, mass[i] * gy, mass[i] * gz}, as[3] = {0.0, 0.0, 0.0};
    slots.accumulate(i, fs, as);
    const double r = pos[kRecordWidth * i + 3];
    const std::size_t m = i - begin;
    if (wall_row[i] == wall_row[i + 1]) {
      storeRecord(out.force + kRecordWidth * m, Record{fs[0], fs[1], fs[2], 0.0});
      storeRecord(out.torque + kRecordWidth * m, Record{r * as[0], r * as[1], r * as[2], 0.0});
      continue;
    }
    const double* p = pos + kRecordWidth * i;     // x, y, z, r
    const double* u = v.vel + kRecordWidth * i;   // vx, vy, vz, 1/m
    const double* w = v.spin + kRecordWidth * i;  // wx, wy, wz, 1/I
    Eigen::Vector3d f(fs[0], fs[1], fs[2]);
    Eigen::Vector3d t = r * Eigen::Vector3d(as[0], as[1], as[2]);
    addWallContacts(law, walls, wc, i, {p[0], p[1], p[2]}, {u[0], u[1], u[2]}, {w[0], w[1], w[2]}, r, u[3], motion.dt,
                    f, t);
    storeRecord(out.force + kRecordWidth * m, Record{f.x(), f.y(), f.z(), 0.0});
    storeRecord(out.torque + kRecordWidth * m, Record{t.x(), t.y(), t.z(), 0.0});
  }
}

// The record of a velocity after one step of PFC local damping
// (locallyDamped) under the force record f, times step_over_mass, for a
// particle that moves; zero for one that does not. The fourth lane (the
// inverse mass or inertia) is kept.
inline Record stepVelocity(Record u, Record f, double step_over_mass, double alpha, bool moves) {
  const Record damped = f - alpha * absolute(f) * signOf(u);
  const Record zero = {0.0, 0.0, 0.0, 0.0};
  return select(maskIf(moves), u + damped * step_over_mass, select(kVectorLanes, zero, u));
}

// Advances the particles of [begin, end), one chunk (at most kChunkSize), by
// one step from their gathered force and torque; returns their largest
// squared displacement since the force list was built (BuildPositions).
// Branch-free (flags become selects), a whole record at a time.
inline double advanceParticles(const MotionParams& motion, const ParticleKernelView& v, const BlockForces& f,
                               std::size_t begin, std::size_t end) {
  const double *sx = v.sx, *sy = v.sy, *sz = v.sz;
  const float *ox = v.ox, *oy = v.oy, *oz = v.oz;
  const std::uint32_t* flags = v.flags;
  const double dt = motion.dt, alpha = motion.local_damping;

  double max_d2 = 0.0;
  for (std::size_t i = begin; i < end; ++i) {
    const std::size_t m = i - begin;
    double* x = v.pos + kRecordWidth * i;
    double* u = v.vel + kRecordWidth * i;
    double* w = v.spin + kRecordWidth * i;
    const std::uint32_t fl = flags[i];
    // A fixed particle keeps zero velocity (whatever its force) and so stays
    // where it is. Locked rotation is a select too: half the particles of a
    // study may be locked, in random order.
    const bool moves = !(fl & flag::kFixed);
    const bool spins = !(fl & (flag::kFixed | flag::kRotationLocked));
#ifdef __AVX__
    const Record velocity =
        stepVelocity(loadRecord(u), loadRecord(f.force + kRecordWidth * m), u[3] * dt, alpha, moves);
    const Record spin = stepVelocity(loadRecord(w), loadRecord(f.torque + kRecordWidth * m), w[3] * dt, alpha, spins);
    const Record old_position = loadRecord(x);
    storeRecord(u, velocity);
    storeRecord(w, spin);
    storeRecord(x, select(kVectorLanes, old_position + velocity * dt, old_position));  // the radius stays
#else
    // Without AVX a record takes two registers: the same arithmetic, one
    // component at a time.
    const double im = u[3] * dt, ii = w[3] * dt;
    const double *fr = f.force + kRecordWidth * m, *tr = f.torque + kRecordWidth * m;
    for (int c = 0; c < 3; ++c) {
      u[c] = moves ? u[c] + locallyDamped(fr[c], u[c], alpha) * im : 0.0;
      x[c] += u[c] * dt;
      w[c] = spins ? w[c] + locallyDamped(tr[c], w[c], alpha) * ii : 0.0;
    }
#endif
    const double dx = (x[0] - sx[i]) - ox[i], dy = (x[1] - sy[i]) - oy[i], dz = (x[2] - sz[i]) - oz[i];
    max_d2 = std::max(max_d2, dx * dx + dy * dy + dz * dz);
  }
  return max_d2;
}

// One block of particles; returns its largest squared displacement since the build.
template <class Law>
double particleBlock(const Law& law, const MotionParams motion, std::span<const Wall> walls, WallContactList& wc,
                     const ParticleKernelView v, std::size_t begin, std::size_t end) {
  BlockForces forces;
  double max_d2 = 0.0;
  for (std::size_t b = begin; b < end; b += kChunkSize) {
    const std::size_t e = std::min(end, b + kChunkSize);
    gatherForces(law, motion, walls, wc, v, b, e, forces);
    max_d2 = std::max(max_d2, advanceParticles(motion, v, forces, b, e));
  }
  return max_d2;
}

}  // namespace detail

// Returns the largest squared displacement since the last build, m^2.
// `loop`, when given, splits the particles between the threads as it learnt
// from its last runs.
template <class Law>
double updateParticles(const Law& law, const MotionParams& motion, std::span<const Wall> walls, const PairList& pairs,
                       WallContactList& wall_contacts, const BuildPositions& built_at, ParticleStore& p,
                       SteadyLoop* loop = nullptr) {
  detail::ParticleKernelView v{};
  v.pos = p.positionRecords(), v.vel = p.velocityRecords(), v.spin = p.spinRecords();
  v.mass = p.mass();
  v.sx = built_at.search[0].data(), v.sy = built_at.search[1].data(), v.sz = built_at.search[2].data();
  v.ox = built_at.refresh_offset[0].data(), v.oy = built_at.refresh_offset[1].data();
  v.oz = built_at.refresh_offset[2].data();
  v.flags = p.flags();
  v.slots = pairs.slots();
  const auto block = [&](std::size_t begin, std::size_t end) {
    return detail::particleBlock(law, motion, walls, wall_contacts, v, begin, end);
  };
  const auto larger = [](double a, double b) { return std::max(a, b); };
  if (loop) return reduceBlocks(p.size(), 0.0, loop->split, loop->partial, block, larger);
  return reduceBlocks(p.size(), 0.0, block, larger);
}

}  // namespace dem
