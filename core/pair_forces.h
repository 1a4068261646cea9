// The generic pair pass: for every slot of the half list, the contact law's
// force on the pair's first particle, written into the slot. Each slot is
// independent, so the loop runs in parallel without locks and vectorises.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "contact_law.h"
#include "cut_lines.h"
#include "lane_groups.h"
#include "pair_list.h"
#include "parallel.h"
#include "particle_store.h"
#include "record_math.h"

namespace dem {

namespace detail {

// Raw views of what the pair pass reads and writes: the particle records
// (lane.h) and the slots.
template <int kHistory>
struct PairKernelView {
  const double *pos, *vel, *spin;  // (x, y, z, r), (vx, vy, vz, 1/m), (wx, wy, wz, 1/I)
  const std::int32_t *first, *second;
  double* hist[kHistory];
  // Slot k's result goes to out[k & out_mask]: the force list (all ones), or
  // a thread's ring of the fused step (result_rings.h).
  PairResult* out;
  std::size_t out_mask = ~std::size_t{0};
  // When set, each chunk asks for its share of the lines a fused step's
  // thread takes over across its cut (cut_lines.h).
  LinesAhead* lines_ahead = nullptr;
};

// Pairs per chunk: the chunk's unpacked inputs (12 doubles a pair) stay in L1.
inline constexpr std::size_t kPairChunk = 64;
static_assert(kPairChunk % kLaneGroup == 0, "a chunk holds whole lane groups");

// What the law loop needs of each pair of a chunk, one contiguous array per
// quantity, so that the loop reads them with unit stride and vectorises
// without gathers: j's position relative to i (m), the radii (m), the surface
// spin r_i w_i + r_j w_j (m/s), j's velocity relative to i (m/s), and the sum
// of the inverse scaled masses (1/kg).
struct PairInputs {
  alignas(64) double dx[kPairChunk], dy[kPairChunk], dz[kPairChunk], ri[kPairChunk];
  alignas(64) double sx[kPairChunk], sy[kPairChunk], sz[kPairChunk], rj[kPairChunk];
  alignas(64) double dvx[kPairChunk], dvy[kPairChunk], dvz[kPairChunk], inv_m_sum[kPairChunk];
};

// A chunk shorter than kPairChunk (the last of a range) runs its loops here,
// padded to whole lane groups (lane_groups.h): they must not write past the
// chunk's end, into slots that are not theirs.
struct PartialChunk {
  alignas(64) double h0[kPairChunk], h1[kPairChunk], h2[kPairChunk];
  alignas(64) PairResult out[kPairChunk];
};

// Stores the transpose of the 4x4 matrix whose rows are a, b, c, d: column q
// of it goes to oq[0..3]. (__builtin_shufflevector: g++ from 12 and clang
// have it, so that clang builds the engine for scripts/tsan.)
inline void storeTransposed(Record a, Record b, Record c, Record d, double* o0, double* o1, double* o2, double* o3) {
  const Record ab_even = __builtin_shufflevector(a, b, 0, 4, 2, 6);
  const Record ab_odd = __builtin_shufflevector(a, b, 1, 5, 3, 7);
  const Record cd_even = __builtin_shufflevector(c, d, 0, 4, 2, 6);
  const Record cd_odd = __builtin_shufflevector(c, d, 1, 5, 3, 7);
  storeRecord(o0, __builtin_shufflevector(ab_even, cd_even, 0, 1, 4, 5));
  storeRecord(o1, __builtin_shufflevector(ab_odd, cd_odd, 0, 1, 4, 5));
  storeRecord(o2, __builtin_shufflevector(ab_even, cd_even, 2, 3, 6, 7));
  storeRecord(o3, __builtin_shufflevector(ab_odd, cd_odd, 2, 3, 6, 7));
}

// The first three lanes of a, the fourth of b.
inline Record withLastOf(Record a, Record b) { return __builtin_shufflevector(a, b, 0, 1, 2, 7); }

// One pair's inputs as three records: (dx, dy, dz, r_i), (spin, r_j),
// (dv, 1/m_i + 1/m_j). Whole-record loads: six per pair instead of twenty.
inline void pairRecords(const double* pos, const double* vel, const double* spin, std::size_t i, std::size_t j,
                        Record& d, Record& s, Record& dv) {
  const Record pi = loadRecord(pos + kRecordWidth * i), pj = loadRecord(pos + kRecordWidth * j);
  const Record vi = loadRecord(vel + kRecordWidth * i), vj = loadRecord(vel + kRecordWidth * j);
  const Record wi = loadRecord(spin + kRecordWidth * i), wj = loadRecord(spin + kRecordWidth * j);
  // The radii read from memory again: one broadcast load each, where taking
  // them out of the loaded records costs three shuffles.
  const double ri = pos[kRecordWidth * i + 3], rj = pos[kRecordWidth * j + 3];
  d = withLastOf(pj - pi, pi);
  s = withLastOf(ri * wi + rj * wj, pj);
  dv = withLastOf(vj - vi, vi + vj);
}

// Fills `in` with the inputs of the n pairs (first[m], second[m]), four
// pairs at a time, and pads them to whole groups with the chunk's last pair.
template <int kHistory>
void unpackPairs(const PairKernelView<kHistory>& v, const std::int32_t* first, const std::int32_t* second,
                 std::size_t n, PairInputs& in) {
  if constexpr (!kRecordInOneRegister) {
    // The transposes cost more than they save: the same arithmetic, one
    // component at a time.
    const std::size_t w = kRecordWidth;
    for (std::size_t m = 0; m < wholeGroups(n); ++m) {
      const std::size_t i = static_cast<std::size_t>(first[std::min(m, n - 1)]);
      const std::size_t j = static_cast<std::size_t>(second[std::min(m, n - 1)]);
      const double *pi = v.pos + w * i, *pj = v.pos + w * j;
      const double *vi = v.vel + w * i, *vj = v.vel + w * j;
      const double *wi = v.spin + w * i, *wj = v.spin + w * j;
      in.dx[m] = pj[0] - pi[0], in.dy[m] = pj[1] - pi[1], in.dz[m] = pj[2] - pi[2];
      in.ri[m] = pi[3], in.rj[m] = pj[3];
      in.sx[m] = pi[3] * wi[0] + pj[3] * wj[0];
      in.sy[m] = pi[3] * wi[1] + pj[3] * wj[1];
      in.sz[m] = pi[3] * wi[2] + pj[3] * wj[2];
      in.dvx[m] = vj[0] - vi[0], in.dvy[m] = vj[1] - vi[1], in.dvz[m] = vj[2] - vi[2];
      in.inv_m_sum[m] = vi[3] + vj[3];
    }
    return;
  }
  for (std::size_t m = 0; m < wholeGroups(n); m += 4) {
    Record d[4], s[4], dv[4];
    for (std::size_t l = 0; l < 4; ++l) {
      const std::size_t q = std::min(m + l, n - 1);
      pairRecords(v.pos, v.vel, v.spin, static_cast<std::size_t>(first[q]), static_cast<std::size_t>(second[q]), d[l],
                  s[l], dv[l]);
    }
    storeTransposed(d[0], d[1], d[2], d[3], in.dx + m, in.dy + m, in.dz + m, in.ri + m);
    storeTransposed(s[0], s[1], s[2], s[3], in.sx + m, in.sy + m, in.sz + m, in.rj + m);
    storeTransposed(dv[0], dv[1], dv[2], dv[3], in.dvx + m, in.dvy + m, in.dvz + m, in.inv_m_sum + m);
  }
}

// Turns a chunk's inputs into contact points, in place: (dx, dy, dz) becomes
// the unit normal, sx the overlap (m), (dvx, dvy, dvz) the velocity of j
// relative to i at the contact (m/s). A loop of its own, short enough that
// the CPU overlaps the square roots of several groups of pairs; inside the
// law's loop each group's root would wait behind the previous group's.
inline void contactGeometry(PairInputs& in, std::size_t n) {
  for (std::size_t m = 0; m < n; ++m) {
    const Eigen::Vector3d d(in.dx[m], in.dy[m], in.dz[m]);
    const double dist2 = d.squaredNorm(), dist = std::sqrt(dist2);
    // 1 / dist as dist / dist^2: the root and the reciprocal run side by side.
    // Coincident centres have no normal: the force along it is then zero.
    const double inv_dist2 = dist2 >= std::numeric_limits<double>::min() ? 1.0 / dist2 : 0.0;
    const Eigen::Vector3d nrm = d * (dist * inv_dist2);
    const Eigen::Vector3d spin(in.sx[m], in.sy[m], in.sz[m]);
    const Eigen::Vector3d rel_velocity = Eigen::Vector3d(in.dvx[m], in.dvy[m], in.dvz[m]) - spin.cross(nrm);
    in.dx[m] = nrm.x(), in.dy[m] = nrm.y(), in.dz[m] = nrm.z();
    in.sx[m] = in.ri[m] + in.rj[m] - dist;
    in.dvx[m] = rel_velocity.x(), in.dvy[m] = rel_velocity.y(), in.dvz[m] = rel_velocity.z();
  }
}

// Writes the results the force loop left in (dvx, dvy, dvz) and (sx, sy, sz)
// to out[0 .. lanes) as records, four pairs at a time: four whole-vector and
// four half-vector stores instead of 24 single ones and their extractions,
// which g++ made of the loop's own stores (on a Zen 5 the pair pass 19 %
// faster for it).
inline void storeResults(const PairInputs& in, std::size_t lanes, PairResult* out) {
  for (std::size_t m = 0; m < lanes; m += 4) {
    double* o = reinterpret_cast<double*>(out + m);  // four records of six doubles, contiguous
    // Each record's first four doubles (force, arm x) are a column of the
    // transpose; its last two (arm y, z) a pair of lanes of ay and az.
    storeTransposed(loadRecord(in.dvx + m), loadRecord(in.dvy + m), loadRecord(in.dvz + m), loadRecord(in.sx + m), o,
                    o + 6, o + 12, o + 18);
    const Record ay = loadRecord(in.sy + m), az = loadRecord(in.sz + m);
    const Record yz_even = __builtin_shufflevector(ay, az, 0, 4, 2, 6),
                 yz_odd = __builtin_shufflevector(ay, az, 1, 5, 3, 7);
    storeHalfRecord(o + 4, __builtin_shufflevector(yz_even, yz_even, 0, 1));
    storeHalfRecord(o + 10, __builtin_shufflevector(yz_odd, yz_odd, 0, 1));
    storeHalfRecord(o + 16, __builtin_shufflevector(yz_even, yz_even, 2, 3));
    storeHalfRecord(o + 22, __builtin_shufflevector(yz_odd, yz_odd, 2, 3));
  }
}

// The law over `lanes` pairs of a chunk (whole groups), with their histories
// at h0..h2 and results at out, in three loops: geometry, the history's
// rotation, the force; with AVX a fourth stores the results (storeResults).
template <class Law>
[[gnu::always_inline]] inline void chunkForces(const Law& law, double dt, PairInputs& in, std::size_t lanes, double* h0,
                                               double* h1, double* h2, PairResult* out) {
  contactGeometry(in, lanes);
  // A law that rotates its history in a stage of its own gets a loop for
  // it, for the same reason as contactGeometry: shorter loops overlap their roots.
  constexpr bool kTwoStages = requires(typename Law::History h) {
    Law::rotateHistory(ContactPoint{}, h);
    law.pairForceOnRotated(ContactPoint{}, dt, h);
  };
  if constexpr (kTwoStages) {
#pragma GCC ivdep
    for (std::size_t m = 0; m < lanes; ++m) {
      ContactPoint c;
      c.normal = Eigen::Vector3d(in.dx[m], in.dy[m], in.dz[m]);
      typename Law::History h(h0[m], h1[m], h2[m]);
      Law::rotateHistory(c, h);
      h0[m] = h[0], h1[m] = h[1], h2[m] = h[2];
    }
  }
#pragma GCC ivdep
  for (std::size_t m = 0; m < lanes; ++m) {
    const Eigen::Vector3d nrm(in.dx[m], in.dy[m], in.dz[m]);
    ContactPoint c;
    c.normal = nrm;
    c.overlap = in.sx[m];
    c.rel_velocity = Eigen::Vector3d(in.dvx[m], in.dvy[m], in.dvz[m]);
    c.radius_i = in.ri[m];
    c.radius_j = in.rj[m];
    c.effective_mass = 1.0 / in.inv_m_sum[m];
    typename Law::History h(h0[m], h1[m], h2[m]);
    Eigen::Vector3d f;
    if constexpr (kTwoStages) {
      f = law.pairForceOnRotated(c, dt, h);
    } else {
      f = law.pairForce(c, dt, h);
    }
    h0[m] = h[0], h1[m] = h[1], h2[m] = h[2];
    const Eigen::Vector3d a = nrm.cross(f);
    if constexpr (kRecordInOneRegister) {
      // Into the chunk's spent inputs, one array per component, for
      // storeResults to write whole records.
      in.dvx[m] = f.x(), in.dvy[m] = f.y(), in.dvz[m] = f.z();
      in.sx[m] = a.x(), in.sy[m] = a.y(), in.sz[m] = a.z();
    } else {
      out[m].force[0] = f.x(), out[m].force[1] = f.y(), out[m].force[2] = f.z();
      out[m].arm[0] = a.x(), out[m].arm[1] = a.y(), out[m].arm[2] = a.z();
    }
  }
  if constexpr (kRecordInOneRegister) storeResults(in, lanes, out);
}

template <class Law>
[[gnu::always_inline]] inline void pairChunks(const Law& law, const PairKernelView<Law::kHistorySize>& v, double dt,
                                              std::size_t begin, std::size_t end) {
  static_assert(Law::kHistorySize == 3, "the pair kernel unpacks three history columns");
  // History columns as separate locals (an array of pointers blocks vectorisation).
  double *h0 = v.hist[0], *h1 = v.hist[1], *h2 = v.hist[2];
  PairInputs in;
  PartialChunk part;
  for (std::size_t chunk = begin; chunk < end; chunk += kPairChunk) {
    const std::size_t n = std::min(kPairChunk, end - chunk);
    // The next chunk's second members: far along the curve for a few pairs in
    // a hundred, whose records then come from memory, not from cache.
    const std::size_t next_end = std::min(end, chunk + n + kPairChunk);
    for (std::size_t q = chunk + n; q < next_end; ++q) {
      const std::size_t j = static_cast<std::size_t>(v.second[q]) * kRecordWidth;
      __builtin_prefetch(v.pos + j), __builtin_prefetch(v.vel + j), __builtin_prefetch(v.spin + j);
    }
    if (v.lines_ahead) v.lines_ahead->next();
    unpackPairs(v, v.first + chunk, v.second + chunk, n, in);
    // A full chunk works in its own slots, a short one in `part`; both
    // through one call, so that they run the very same instructions. So does
    // a chunk that would wrap around the end of a ring.
    const std::size_t at = chunk & v.out_mask;
    const bool full = n == kPairChunk && at + (n - 1) == ((chunk + n - 1) & v.out_mask);
    const std::size_t lanes = wholeGroups(n);
    if (!full) {
      for (std::size_t m = 0; m < lanes; ++m) {
        const std::size_t k = chunk + std::min(m, n - 1);
        part.h0[m] = h0[k], part.h1[m] = h1[k], part.h2[m] = h2[k];
      }
    }
    chunkForces(law, dt, in, lanes, full ? h0 + chunk : part.h0, full ? h1 + chunk : part.h1,
                full ? h2 + chunk : part.h2, full ? v.out + at : part.out);
    if (!full) {
      for (std::size_t m = 0; m < n; ++m) {
        const std::size_t k = chunk + m;
        h0[k] = part.h0[m], h1[k] = part.h1[m], h2[k] = part.h2[m];
        v.out[k & v.out_mask] = part.out[m];
      }
    }
  }
}

template <int kHistory>
PairKernelView<kHistory> pairKernelView(const ParticleStore& p, PairList& list) {
  PairKernelView<kHistory> v{};
  v.pos = p.positionRecords(), v.vel = p.velocityRecords(), v.spin = p.spinRecords();
  v.first = list.first.data(), v.second = list.second.data();
  for (int q = 0; q < kHistory; ++q) v.hist[q] = list.history[static_cast<std::size_t>(q)].data();
  v.out = list.result.data();
  return v;
}

template <class Law>
void pairBlock(const Law law, const PairKernelView<Law::kHistorySize> v, double dt, std::size_t begin,
               std::size_t end) {
  // A law whose stiffness is one constant gets a loop of its own, in which the
  // compiler knows it: the stiffness from the radii (a division per pair, on
  // the same unit as the loop's square roots) is then not computed and thrown
  // away by a select.
  if constexpr (requires { law.hasConstantStiffness(); }) {
    if (law.hasConstantStiffness()) {
      pairChunks(law, v, dt, begin, end);
      return;
    }
  }
  pairChunks(law, v, dt, begin, end);
}

}  // namespace detail

// `loop`, when given, splits the slots between the threads as it learnt from its last runs.
template <class Law>
void computePairForces(const Law& law, const ParticleStore& p, PairList& list, double dt,
                       SteadyLoop<>* loop = nullptr) {
  const auto v = detail::pairKernelView<Law::kHistorySize>(p, list);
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
