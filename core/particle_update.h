// The per-particle pass of a step, one write per particle: gather the pair
// forces of its slots in a fixed order, add body and wall forces, apply local
// damping, and advance velocity and position (leapfrog: v(t+dt/2), x(t+dt)).
#pragma once

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "contact_law.h"
#include "displacement_watch.h"
#include "integrator.h"
#include "pair_list.h"
#include "parallel.h"
#include "particle_store.h"
#include "record_math.h"
#include "slot_sums.h"
#include "wall_contact_list.h"
#include "wall_forces.h"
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
  bool segmented_slot_sums;  // sum the slots with sumSlotsOfBlock, not row by row (segmentedSlotSums)
  // The list's partner entries when the segmented sum should ask for partner
  // slots ahead (prefetchesPartnerSlots), else 0.
  std::size_t partner_prefetch_entries;
  bool measure_displacement;  // PassDisplacement::since_refresh2 wanted (sx..oz read)
};

// Particle i's squared displacement since the force list's refresh, m^2.
// The pass and System::measureDisplacement2 call this one compiled function,
// so that both give the same bits (inlined, each could contract its products
// into fused multiply-adds its own way).
[[gnu::noinline]] inline double displacementSinceRefresh2(const ParticleKernelView& v, std::size_t i) {
  const double* x = v.pos + kRecordWidth * i;
  const double dx = (x[0] - v.sx[i]) - v.ox[i], dy = (x[1] - v.sy[i]) - v.oy[i], dz = (x[2] - v.sz[i]) - v.oz[i];
  return dx * dx + dy * dy + dz * dz;
}

// Particles per thread up to which the gather sums slots row by row. The rows
// have 0 to 6 slots, and their loop exits are random, but the same at every
// step until the force list changes: a Zen 5 learns the exits of about 8k
// particles per core (the cyclic case of 12k spheres on 2 threads was 8 %
// faster row by row; on 1 thread, 12k a core, 12 % slower, 40.2 s against
// 35.3 s; the race's 15k on 2 threads faster row by row, its 30k slower).
// Beyond that the segmented sum wins, in every build since its slots are
// added in place (slot_sums.h). Measured then on a Zen 5: a threshold of
// 4096 or 2048 made 8k and the NGI device on 2 threads slower; the portable
// build, which until then summed row by row at every size, ran the race's
// 15k and 30k step 13-14 % faster on 1 thread segmented.
// Both give the same bits, so the choice never changes a result.
inline constexpr std::size_t kRowGatherParticlesPerThread = 8192;

// Whether the gather should use the segmented slot sums for n particles on `threads` threads.
inline bool segmentedSlotSums(std::size_t n, int threads) {
  return n > kRowGatherParticlesPerThread * static_cast<std::size_t>(std::max(threads, 1));
}

// Particles from which the gather asks for its partner slots ahead
// (slot_sums.h). Beyond the L3 the slots of far partners come from memory:
// 512k and 1M particles 3-8 % faster a step for it on a Zen 5; 128k on 1 thread
// 3 % slower (docs/performance.md, "Far partners beyond the L3"). The fused
// step, which forwards the far results instead (forwarded_results.h), does
// not; the two passes (System::StepSchedule::TwoPasses) still do.
inline constexpr std::size_t kPrefetchPartnerSlotsFromParticles = std::size_t{1} << 18;

inline bool prefetchesPartnerSlots(std::size_t n) { return n >= kPrefetchPartnerSlotsFromParticles; }

// The force (N) and torque (N m) of one chunk of particles, from the gather
// to the integration, instead of six columns written and read back through
// memory at every step.
// Records as the particle's own (lane.h), the fourth lane zero, so that
// the integration works on whole records.
struct BlockForces {
  alignas(64) double force[kRecordWidth * kChunkSize];
  alignas(64) double torque[kRecordWidth * kChunkSize];
};

// Gathers the force and torque on every particle of [begin, end), at most
// kChunkSize, from its pair slots (in a fixed order, slot_sums.h) and then its
// wall contacts (wall_forces.h), into `out` (index i - begin); writes what its
// wall contacts do to each wall into the chunk's wall_totals (one for each
// wall; wall_touched marks those written).
template <class Law>
void gatherForces(const Law& law, const MotionParams& motion, std::span<const Wall> walls, WallContactList& wc,
                  const ParticleKernelView& v, std::size_t begin, std::size_t end, BlockForces& out,
                  WallTotals* wall_totals, std::uint8_t* wall_touched) {
  static_assert(kChunkSize <= kSlotSumBlock);
  // Locals, so that the stores to `out` cannot be taken to change them.
  const double *mass = v.mass, *pos = v.pos;
  const std::int32_t* wall_row = wc.row_start.data();
  const double gx = motion.gravity.x(), gy = motion.gravity.y(), gz = motion.gravity.z();

  const std::size_t first_entry = static_cast<std::size_t>(wall_row[begin]);
  const std::size_t entries = static_cast<std::size_t>(wall_row[end]) - first_entry;
  static thread_local WallEntryBatch batch;  // grows to the largest chunk once
  batch.reset(first_entry, entries);
  const auto wall_inputs = [&](std::size_t i) {
    if (wall_row[i] == wall_row[i + 1]) return;
    wallEntryInputs<Law::kHistorySize>(walls, wc, i, i - begin, pos + kRecordWidth * i, v.vel + kRecordWidth * i,
                                       v.spin + kRecordWidth * i, batch);
  };

  if (v.segmented_slot_sums) {
    BlockSlotSums sums;
    for (std::size_t i = begin; i < end; ++i) {
      double* s = sums.sum(i - begin);
      storeRecord(s, Record{mass[i] * gx, mass[i] * gy, mass[i] * gz, 0.0});
      storeHalfRecord(s + 4, HalfRecord{0.0, 0.0});
    }
    sumSlotsOfBlock(v.slots, begin, end, sums, v.partner_prefetch_entries);
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t m = i - begin;
      const double* s = sums.sum(m);  // f0, f1, f2, a0, a1, a2
      const double r = pos[kRecordWidth * i + 3];
      storeRecord(out.force + kRecordWidth * m, Record{s[0], s[1], s[2], 0.0});
      storeRecord(out.torque + kRecordWidth * m, Record{r * s[3], r * s[4], r * s[5], 0.0});
    }
    if (entries > 0)
      for (std::size_t i = begin; i < end; ++i) wall_inputs(i);
  } else {
    // Row by row: the same bits.
    for (std::size_t i = begin; i < end; ++i) {
      double fs[3] = {mass[i] * gx, mass[i] * gy, mass[i] * gz}, as[3] = {0.0, 0.0, 0.0};
      v.slots.accumulate(i, fs, as);
      const double r = pos[kRecordWidth * i + 3];
      const std::size_t m = i - begin;
      storeRecord(out.force + kRecordWidth * m, Record{fs[0], fs[1], fs[2], 0.0});
      storeRecord(out.torque + kRecordWidth * m, Record{r * as[0], r * as[1], r * as[2], 0.0});
      wall_inputs(i);
    }
  }
  // Only the walls a chunk's entries reach get its totals, marked in
  // wall_touched (System::reduceWallForces skips the others): zeroing every
  // chunk's totals for every wall cost the 1M step about 3 %, and the NGI
  // device (a wall a ring) 2 %, on a Zen 5; its marks are a byte a wall.
  std::fill(wall_touched, wall_touched + walls.size(), std::uint8_t{0});
  if (entries == 0) return;
  wallEntryForces(law, motion.dt, wc, batch);
  addWallEntryForces(batch, out.force, out.torque);
  addToWallTotals(wc, batch, wall_totals, wall_touched);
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
// one step from their gathered force and torque; returns a bound of the
// largest squared distance they moved, and with kMeasure their largest
// squared displacement since the force list was built (BuildPositions).
// Branch-free (flags become selects), a whole record at a time.
template <bool kMeasure>
PassDisplacement advanceChunk(const MotionParams& motion, const ParticleKernelView& v, const BlockForces& f,
                              std::size_t begin, std::size_t end) {
  const std::uint32_t* flags = v.flags;
  const double dt = motion.dt, alpha = motion.local_damping;

  double max_d2 = 0.0, max_step2 = 0.0;
  Record largest_moved2 = {0.0, 0.0, 0.0, 0.0};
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
    if constexpr (kRecordInOneRegister) {
      const Record velocity =
          stepVelocity(loadRecord(u), loadRecord(f.force + kRecordWidth * m), u[3] * dt, alpha, moves);
      const Record spin = stepVelocity(loadRecord(w), loadRecord(f.torque + kRecordWidth * m), w[3] * dt, alpha, spins);
      const Record old_position = loadRecord(x);
      const Record position = select(kVectorLanes, old_position + velocity * dt, old_position);  // the radius stays
      storeRecord(u, velocity);
      storeRecord(w, spin);
      storeRecord(x, position);
      // Lane by lane: the sum of the largest squares bounds each particle's
      // squared move, with no horizontal sum per particle.
      const Record moved = position - old_position;  // the fourth lane 0
      const Record moved2 = moved * moved;
      largest_moved2 = largest_moved2 > moved2 ? largest_moved2 : moved2;
    } else {
      // The same arithmetic, one component at a time.
      const double im = u[3] * dt, ii = w[3] * dt;
      const double *fr = f.force + kRecordWidth * m, *tr = f.torque + kRecordWidth * m;
      double step2 = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double was = x[c];
        u[c] = moves ? u[c] + locallyDamped(fr[c], u[c], alpha) * im : 0.0;
        x[c] += u[c] * dt;
        w[c] = spins ? w[c] + locallyDamped(tr[c], w[c], alpha) * ii : 0.0;
        step2 += (x[c] - was) * (x[c] - was);
      }
      max_step2 = std::max(max_step2, step2);
    }
    if constexpr (kMeasure) max_d2 = std::max(max_d2, displacementSinceRefresh2(v, i));
  }
  if constexpr (kRecordInOneRegister) max_step2 = largest_moved2[0] + largest_moved2[1] + largest_moved2[2];
  return {max_d2, max_step2};
}

inline PassDisplacement advanceParticles(const MotionParams& motion, const ParticleKernelView& v, const BlockForces& f,
                                         std::size_t begin, std::size_t end) {
  return v.measure_displacement ? advanceChunk<true>(motion, v, f, begin, end)
                                : advanceChunk<false>(motion, v, f, begin, end);
}

// A run of whole chunks of particles, [begin, end) (begin a multiple of
// kChunkSize); returns how far its particles moved (PassDisplacement), and
// writes each chunk's wall totals (wc.chunk_totals, sized by prepareChunkTotals).
template <class Law>
PassDisplacement particleBlock(const Law& law, const MotionParams motion, std::span<const Wall> walls,
                               WallContactList& wc, const ParticleKernelView v, std::size_t begin, std::size_t end) {
  BlockForces forces;
  PassDisplacement travel;
  for (std::size_t b = begin; b < end; b += kChunkSize) {
    const std::size_t e = std::min(end, b + kChunkSize);
    const std::size_t at = b / kChunkSize * walls.size();
    gatherForces(law, motion, walls, wc, v, b, e, forces, wc.chunk_totals.data() + at, wc.chunk_touched.data() + at);
    travel = travel.larger(advanceParticles(motion, v, forces, b, e));
  }
  return travel;
}

inline ParticleKernelView particleKernelView(const PairList& pairs, const BuildPositions& built_at, ParticleStore& p,
                                             bool measure_displacement) {
  ParticleKernelView v{};
  v.measure_displacement = measure_displacement;
  v.pos = p.positionRecords(), v.vel = p.velocityRecords(), v.spin = p.spinRecords();
  v.mass = p.mass();
  v.sx = built_at.search[0].data(), v.sy = built_at.search[1].data(), v.sz = built_at.search[2].data();
  v.ox = built_at.refresh_offset[0].data(), v.oy = built_at.refresh_offset[1].data();
  v.oz = built_at.refresh_offset[2].data();
  v.flags = p.flags();
  v.slots = pairs.slots();
  v.segmented_slot_sums = segmentedSlotSums(p.size(), omp_get_max_threads());
  v.partner_prefetch_entries = prefetchesPartnerSlots(p.size()) ? pairs.partner_slot.size() : 0;
  return v;
}

}  // namespace detail

// Returns how far the particles moved (PassDisplacement; the displacement
// since the force list's refresh only when `measure_displacement`).
// `loop`, when given, splits the particles between the threads as it learnt
// from its last runs.
template <class Law>
PassDisplacement updateParticles(const Law& law, const MotionParams& motion, std::span<const Wall> walls,
                                 const PairList& pairs, WallContactList& wall_contacts, const BuildPositions& built_at,
                                 ParticleStore& p, bool measure_displacement = true,
                                 SteadyLoop<PassDisplacement>* loop = nullptr) {
  const detail::ParticleKernelView v = detail::particleKernelView(pairs, built_at, p, measure_displacement);
  wall_contacts.prepareChunkTotals(chunkCount(p.size()), walls.size());
  const auto block = [&](std::size_t begin, std::size_t end) {
    return detail::particleBlock(law, motion, walls, wall_contacts, v, begin, end);
  };
  const auto larger = [](const PassDisplacement& a, const PassDisplacement& b) { return a.larger(b); };
  if (loop) return reduceBlocks(p.size(), PassDisplacement{}, loop->split, loop->partial, block, larger);
  return reduceBlocks(p.size(), PassDisplacement{}, block, larger);
}

}  // namespace dem
