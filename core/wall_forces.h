// The wall contacts of a chunk of particles, in three passes: their gaps, one
// sphere at a time (walls differ in shape, and a ring's gap depends on the
// other rings of its stack); the contact law over all the chunk's entries at
// once, a loop that vectorises as the pair pass does; and the forces added to
// their spheres in entry order. Run one entry at a time, the law's scalar
// square roots, divisions and branches on sliding cost about 30 ns an entry
// on a Zen 5, a tenth of the race's step.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "aligned_vector.h"
#include "contact_law.h"
#include "lane_groups.h"
#include "record_math.h"
#include "wall_contact_list.h"
#include "walls.h"

namespace dem {
namespace detail {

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

// The wall entries of one chunk: what the law needs of each, and what it
// gives back. Entry k is the wall contact `first + k`.
class WallEntryBatch {
 public:
  // clang-format off
  enum Column {
    kNormalX, kNormalY, kNormalZ,  // unit, sphere centre towards the wall
    kOverlap,                      // m; 0 where the wall does not apply
    kRelVelX, kRelVelY, kRelVelZ,  // m/s, the wall surface relative to the sphere's, at the contact
    kRadius, kInvMass,             // m, 1/kg: the sphere's
    kWallStiffness, kFriction,     // N/m, -
    kArmX, kArmY, kArmZ,           // m, contact point relative to the wall origin
    kForceX, kForceY, kForceZ,     // N, on the sphere
    kTorqueX, kTorqueY, kTorqueZ,  // N m, on the sphere
    // The law's results on their way to the wall contact list, written
    // there for the batch's own entries only (the law runs whole lane groups).
    kHistory0, kHistory1, kHistory2,                 // the law's history
    kWallForceX, kWallForceY, kWallForceZ,           // N, on the wall
    kWallMomentX, kWallMomentY, kWallMomentZ,        // N m, on the wall about its origin
    kContactStiffness, kNormalForce,                 // N/m, N
    kColumnCount
  };
  // clang-format on
  static constexpr Column kFirstInput = kNormalX, kLastInput = kArmZ;

  // Room for n entries starting at wall contact `first_entry`, and for the
  // copies of the last that pad them to whole lane groups (grows, never shrinks).
  void reset(std::size_t first_entry, std::size_t n) {
    first = first_entry, count = n;
    if (wholeGroups(n) > capacity_) {
      capacity_ = std::max(wholeGroups(n), 2 * capacity_);
      data_.resize(kColumnCount * capacity_);
      owner.resize(capacity_);
    }
  }
  double* column(Column c) { return data_.data() + static_cast<std::size_t>(c) * capacity_; }
  const double* column(Column c) const { return data_.data() + static_cast<std::size_t>(c) * capacity_; }

  std::size_t first = 0, count = 0;
  AlignedVector<std::int32_t> owner;  // the entry's sphere, as its index in the chunk

 private:
  std::size_t capacity_ = 0;
  AlignedVector<double> data_;
};

// Entries first .. first + gaps.size() of the batch, for sphere m of the
// chunk (position, velocity and spin records), from their walls' gaps.
inline void fillWallEntries(std::span<const Wall> walls, std::span<const std::int32_t> row,
                            std::span<const WallGap> gaps, std::size_t first, std::size_t m, const double* position,
                            const double* velocity, const double* spin, WallEntryBatch& batch) {
  using C = WallEntryBatch;
  const Eigen::Vector3d xi(position[0], position[1], position[2]);
  const Eigen::Vector3d vi(velocity[0], velocity[1], velocity[2]), wi(spin[0], spin[1], spin[2]);
  const double ri = position[3];
  for (std::size_t a = 0; a < row.size(); ++a) {
    const std::size_t k = first + a;
    const Wall& wall = walls[static_cast<std::size_t>(row[a])];
    const WallGap& gap = gaps[a];
    const bool applies = gap.applies && gap.distance < ri;
    const Eigen::Vector3d rel_velocity = gap.surface_velocity - vi - ri * wi.cross(gap.normal);
    const Eigen::Vector3d arm =
        applies ? Eigen::Vector3d(xi + gap.distance * gap.normal - wall.origin) : Eigen::Vector3d::Zero();
    batch.owner[k] = static_cast<std::int32_t>(m);
    for (int c = 0; c < 3; ++c) {
      batch.column(C::Column(C::kNormalX + c))[k] = gap.normal[c];
      batch.column(C::Column(C::kRelVelX + c))[k] = rel_velocity[c];
      batch.column(C::Column(C::kArmX + c))[k] = arm[c];
    }
    batch.column(C::kOverlap)[k] = applies ? ri - gap.distance : 0.0;
    batch.column(C::kRadius)[k] = ri;
    batch.column(C::kInvMass)[k] = velocity[3];
    batch.column(C::kWallStiffness)[k] = wall.stiffness;
    batch.column(C::kFriction)[k] = wall.friction;
  }
}

// Pass 1: the gaps of sphere i's entries into the batch (chunk index m).
template <int kHistorySize>
void wallEntryInputs(std::span<const Wall> walls, WallContactList& wc, std::size_t i, std::size_t m,
                     const double* position, const double* velocity, const double* spin, WallEntryBatch& batch) {
  const std::span<const std::int32_t> row = wc.row(i);
  const Eigen::Vector3d xi(position[0], position[1], position[2]);
  const double ri = position[3];
  const std::size_t first = static_cast<std::size_t>(wc.row_start[i]) - batch.first;
  const auto fill = [&](std::span<const WallGap> gaps) {
    fillWallEntries(walls, row, gaps, first, m, position, velocity, spin, batch);
  };
  // Each wall's gap once: a ring's contact gap depends on the other rings of
  // its stack. Most rows hold one wall, whose gap is its own. A plane's gap is
  // used where it is computed: copied into a variable first, its fields
  // written one by one and read back in pairs cost a failed store forward
  // (a fifth of this pass on a Zen 3).
  if (row.size() == 1) {
    const Wall& wall = walls[static_cast<std::size_t>(row[0])];
    if (wall.shape == WallShape::Plane) {
      const WallGap gap = planeGap(wall, xi, 0.0);
      fill(std::span<const WallGap>(&gap, 1));
    } else {
      const WallGap gap = wallGap(wall, xi, ri, 0.0);
      fill(std::span<const WallGap>(&gap, 1));
    }
    return;
  }
  static thread_local std::vector<WallGap> several;
  several.resize(std::max(several.size(), row.size()));
  const std::span<WallGap> gaps(several.data(), row.size());
  contactGaps(walls, row, xi, ri, gaps);
  handStackHistoryOn<kHistorySize>(walls, wc, i, gaps, ri);
  fill(gaps);
}

// Pass 2: the law on every entry of the batch; writes the entries' histories
// and what each contact does to its wall (zero where it does not touch).
template <class Law>
void wallEntryForces(const Law& law, double dt, WallContactList& wc, WallEntryBatch& batch) {
  static_assert(Law::kHistorySize == 3, "the wall pass unpacks three history columns");
  using C = WallEntryBatch;
  const std::size_t n = batch.count, lanes = wholeGroups(n);
  if (n == 0) return;
  // Pad the inputs with copies of the last entry, and take the histories in.
  for (int col = C::kFirstInput; col <= C::kLastInput; ++col) {
    double* x = batch.column(C::Column(col));
    for (std::size_t k = n; k < lanes; ++k) x[k] = x[n - 1];
  }
  for (std::size_t q = 0; q < 3; ++q) {
    const double* from = wc.history[q].data() + batch.first;
    double* to = batch.column(C::Column(C::kHistory0 + q));
    // A plain copy (one vector loop), then the pad: indexing every lane by
    // min(k, n - 1) made this a scalar loop, 14 % of this pass's samples.
    std::copy(from, from + n, to);
    std::fill(to + n, to + lanes, from[n - 1]);
  }
  double *h0 = batch.column(C::kHistory0), *h1 = batch.column(C::kHistory1), *h2 = batch.column(C::kHistory2);
  double *wfx = batch.column(C::kWallForceX), *wfy = batch.column(C::kWallForceY), *wfz = batch.column(C::kWallForceZ);
  double *wmx = batch.column(C::kWallMomentX), *wmy = batch.column(C::kWallMomentY),
         *wmz = batch.column(C::kWallMomentZ);
  double *stiffness = batch.column(C::kContactStiffness), *normal_force = batch.column(C::kNormalForce);
  const double *nx = batch.column(C::kNormalX), *ny = batch.column(C::kNormalY), *nz = batch.column(C::kNormalZ);
  const double *vx = batch.column(C::kRelVelX), *vy = batch.column(C::kRelVelY), *vz = batch.column(C::kRelVelZ);
  const double *ax = batch.column(C::kArmX), *ay = batch.column(C::kArmY), *az = batch.column(C::kArmZ);
  const double *overlap = batch.column(C::kOverlap), *radius = batch.column(C::kRadius);
  const double *inv_mass = batch.column(C::kInvMass), *kw = batch.column(C::kWallStiffness);
  const double* mu = batch.column(C::kFriction);
  double *fx = batch.column(C::kForceX), *fy = batch.column(C::kForceY), *fz = batch.column(C::kForceZ);
  double *tx = batch.column(C::kTorqueX), *ty = batch.column(C::kTorqueY), *tz = batch.column(C::kTorqueZ);
#pragma GCC ivdep
  for (std::size_t k = 0; k < lanes; ++k) {
    ContactPoint c;
    c.normal = Eigen::Vector3d(nx[k], ny[k], nz[k]);
    c.overlap = overlap[k];
    c.rel_velocity = Eigen::Vector3d(vx[k], vy[k], vz[k]);
    c.radius_i = radius[k];
    c.radius_j = 0.0;
    c.effective_mass = 1.0 / inv_mass[k];
    typename Law::History h(h0[k], h1[k], h2[k]);
    const Eigen::Vector3d fw = law.wallForce(c, kw[k], mu[k], dt, h);
    // Exact zeros where it does not touch: a candidate within the skin
    // forgets its history and gives its wall nothing.
    const bool touching = c.overlap > 0.0;
    h0[k] = touching ? h[0] : 0.0;
    h1[k] = touching ? h[1] : 0.0;
    h2[k] = touching ? h[2] : 0.0;
    const Eigen::Vector3d torque = c.radius_i * c.normal.cross(fw);
    fx[k] = fw.x(), fy[k] = fw.y(), fz[k] = fw.z();
    tx[k] = torque.x(), ty[k] = torque.y(), tz[k] = torque.z();
    const Eigen::Vector3d moment = Eigen::Vector3d(ax[k], ay[k], az[k]).cross(-fw);
    wfx[k] = touching ? -fw.x() : 0.0;
    wfy[k] = touching ? -fw.y() : 0.0;
    wfz[k] = touching ? -fw.z() : 0.0;
    wmx[k] = touching ? moment.x() : 0.0;
    wmy[k] = touching ? moment.y() : 0.0;
    wmz[k] = touching ? moment.z() : 0.0;
    stiffness[k] = touching ? law.wallNormalStiffness(c.radius_i, kw[k]) : 0.0;
    normal_force[k] = touching ? -fw.dot(c.normal) : 0.0;  // the wall is pushed along n, away from the sphere
  }
  // Copies only, no arithmetic: the batch's own entries.
  const auto copy_out = [&](const double* from, double* to) { std::copy(from, from + n, to + batch.first); };
  for (std::size_t q = 0; q < 3; ++q) {
    copy_out(batch.column(C::Column(C::kHistory0 + q)), wc.history[q].data());
    copy_out(batch.column(C::Column(C::kWallForceX + q)), wc.force[q].data());
    copy_out(batch.column(C::Column(C::kWallMomentX + q)), wc.moment[q].data());
  }
  copy_out(stiffness, wc.stiffness.data());
  copy_out(normal_force, wc.normal_force.data());
}

// Pass 3: each touching entry's force and torque added to its sphere's
// records (force[4 m], torque[4 m]), in entry order.
inline void addWallEntryForces(const WallEntryBatch& batch, double* force, double* torque) {
  using C = WallEntryBatch;
  const double* overlap = batch.column(C::kOverlap);
  const double *fx = batch.column(C::kForceX), *fy = batch.column(C::kForceY), *fz = batch.column(C::kForceZ);
  const double *tx = batch.column(C::kTorqueX), *ty = batch.column(C::kTorqueY), *tz = batch.column(C::kTorqueZ);
  for (std::size_t k = 0; k < batch.count; ++k) {
    const std::size_t m = static_cast<std::size_t>(batch.owner[k]);
    // A select, not a branch: which candidates touch changes at random.
    const RecordMask touching = maskIf(overlap[k] > 0.0);
    double* f = force + kRecordWidth * m;
    double* t = torque + kRecordWidth * m;
    const Record fr = loadRecord(f), tr = loadRecord(t);
    storeRecord(f, select(touching, fr + Record{fx[k], fy[k], fz[k], 0.0}, fr));
    storeRecord(t, select(touching, tr + Record{tx[k], ty[k], tz[k], 0.0}, tr));
  }
}

// What the batch's entries do to their walls, added to `totals` (one for
// each wall; touched[w] says whether totals[w] is written yet, and is set
// here): each run of consecutive entries on one wall summed in entry
// order in registers, then added to its wall's total. Adding every entry to
// the totals in memory instead chains each addition to the store of the one
// before (and the compiler's wider loads of those totals fail to forward
// from the stores), which cost more than the serial sum it replaced.
// Entries that do not touch hold exact zeros; selecting zero for them keeps
// a sum of non-numbers out and needs no branch on which candidates touch.
inline void addToWallTotals(const WallContactList& wc, const WallEntryBatch& batch, WallTotals* totals,
                            std::uint8_t* touched) {
  using C = WallEntryBatch;
  const double *fx = batch.column(C::kWallForceX), *fy = batch.column(C::kWallForceY),
               *fz = batch.column(C::kWallForceZ);
  const double *mx = batch.column(C::kWallMomentX), *my = batch.column(C::kWallMomentY),
               *mz = batch.column(C::kWallMomentZ);
  const double *stiffness = batch.column(C::kContactStiffness), *normal_force = batch.column(C::kNormalForce);
  const std::int32_t* wall = wc.wall.data() + batch.first;
  for (std::size_t k = 0; k < batch.count;) {
    const std::int32_t w = wall[k];
    WallTotals run;
    for (; k < batch.count && wall[k] == w; ++k) {
      const bool touching = stiffness[k] != 0.0;
      run.force[0] += touching ? fx[k] : 0.0;
      run.force[1] += touching ? fy[k] : 0.0;
      run.force[2] += touching ? fz[k] : 0.0;
      run.moment[0] += touching ? mx[k] : 0.0;
      run.moment[1] += touching ? my[k] : 0.0;
      run.moment[2] += touching ? mz[k] : 0.0;
      run.stiffness_sum += stiffness[k];
      run.normal_force += touching ? normal_force[k] : 0.0;
      run.contacts += touching ? 1.0 : 0.0;
    }
    // A wall's first run in the chunk starts its total (as zero plus the run:
    // the bits a zeroed total would get), and marks it written. The sum is
    // formed in registers: zeroing the total in memory and adding to it there
    // made each first run wait on its store (8 % of the gather's samples in
    // the cyclic NGI run).
    WallTotals sum;
    if (touched[w]) sum = totals[w];
    touched[w] = 1;
    sum += run;
    totals[w] = sum;
  }
}

}  // namespace detail
}  // namespace dem
