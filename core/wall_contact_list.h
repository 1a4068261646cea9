// Sphere-wall contacts in two levels, as the pairs' lists (pair_list.h). The
// candidates are the (sphere, wall) pairs whose surfaces were within the skin
// at the last cell search, a short list of its own: most spheres touch no
// wall. The contact list, refreshed from them with the pairs' force list,
// holds those within the force list's gap, stored by particle (CSR): for
// particle i, wall[row_start[i] .. row_start[i+1]). Each entry keeps its own
// history; the particle pass writes what the contact did so the walls' totals
// can be summed in a fixed order. Only contact-list entries are evaluated: in
// the NGI device 29 % of the candidates are farther than the gap.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "aligned_vector.h"
#include "particle_store.h"
#include "walls.h"

namespace dem {

// The sums over some wall contacts of what they do to one wall.
struct WallTotals {
  double force[3] = {0.0, 0.0, 0.0};   // N, on the wall
  double moment[3] = {0.0, 0.0, 0.0};  // N m, about the wall origin
  double stiffness_sum = 0.0;          // N/m, of the contacts touching
  double normal_force = 0.0;           // N, pressing on the wall
  double contacts = 0.0;               // how many touch (a whole number)

  // Field by field, each the sum so far plus the other's.
  WallTotals& operator+=(const WallTotals& other) {
    for (int c = 0; c < 3; ++c) {
      force[c] += other.force[c];
      moment[c] += other.moment[c];
    }
    stiffness_sum += other.stiffness_sum;
    normal_force += other.normal_force;
    contacts += other.contacts;
    return *this;
  }
};

// (particle[k], wall[k]), ascending by particle and, within one, by wall.
struct WallCandidateList {
  AlignedVector<std::int32_t> particle;
  AlignedVector<std::int32_t> wall;

  std::size_t size() const { return wall.size(); }
};

struct WallContactList {
  AlignedVector<std::int32_t> row_start;  // n + 1
  AlignedVector<std::int32_t> wall;       // wall index of each entry
  std::vector<AlignedVector<double>> history;
  // Written by the particle pass: force on the wall (N), its moment about the
  // wall origin (N m), and the contact normal stiffness (N/m, 0 when apart).
  AlignedVector<double> force[3];
  AlignedVector<double> moment[3];
  AlignedVector<double> stiffness;
  AlignedVector<double> normal_force;  // N, pressing on the wall
  // What each chunk of particles' contacts (parallel.h's kChunkSize) did to
  // each wall, summed in entry order by the particle pass: System sums them in
  // chunk order, so the walls' totals are summed in parallel and still in an
  // order that depends neither on the threads nor on where their ranges are
  // cut. Chunk c's totals for wall w are chunk_totals[c * walls + w];
  // rewritten at every pass, never saved. chunk_touched[c * walls + w] is 1
  // where chunk c has entries on wall w (its totals written), 0 where not.
  std::vector<WallTotals> chunk_totals;
  std::vector<std::uint8_t> chunk_touched;
  // For each wall, the least surface clearance (m) at this list's build of
  // its candidates left out of it (+inf when it left none out): until the
  // wall and a particle together move that far, no left-out candidate can
  // touch (System::forceListStale). A candidate outside a bounded wall's
  // extent counts the gap, the least it can be.
  std::vector<double> least_clearance;

  std::size_t size() const { return wall.size(); }
  // Room for the totals of `chunks` chunks on `walls` walls (allocates only when either changes).
  void prepareChunkTotals(std::size_t chunks, std::size_t walls) {
    if (chunk_totals.size() != chunks * walls) chunk_totals.assign(chunks * walls, WallTotals{});
    if (chunk_touched.size() != chunks * walls) chunk_touched.assign(chunks * walls, 0);
  }
  // The wall indices of particle i's entries.
  std::span<const std::int32_t> row(std::size_t i) const {
    return {wall.data() + row_start[i], static_cast<std::size_t>(row_start[i + 1] - row_start[i])};
  }
};

// Adds the totals of chunks [first, last) to sums[0, walls), chunk by chunk
// in order, each chunk's walls in order; a wall the chunk's entries do not
// reach (unmarked) adds zero and is skipped (a sum that starts at +0 never
// becomes -0, so adding +0 changes no bit). In a specimen most chunks lie
// inside, away from the walls, and most of the others reach one or two.
inline void addChunkTotals(const WallContactList& wc, std::size_t walls, std::size_t first, std::size_t last,
                           WallTotals* sums) {
  const WallTotals* totals = wc.chunk_totals.data();
  const std::uint8_t* touched = wc.chunk_touched.data();
  for (std::size_t c = first * walls; c < last * walls; c += walls)  // c: the chunk's first total
    for (std::size_t w = 0; w < walls; ++w)
      if (touched[c + w]) sums[w] += totals[c + w];
}

// Lists every (particle, wall) whose surfaces are within skin of each other.
void buildWallCandidateList(const ParticleStore& particles, std::span<const Wall> walls, double skin,
                            WallCandidateList& out);

// Lists the candidates within `gap`, and carries histories and last forces
// over from `previous`, whose particle new_to_old[i] is now particle i (empty:
// the same particles in the same order; see buildPairList). Sets the walls'
// least clearances.
void buildWallContactList(const ParticleStore& particles, std::span<const Wall> walls,
                          const WallCandidateList& candidates, double gap, int history_size,
                          std::span<const std::int32_t> new_to_old, const WallContactList& previous,
                          WallContactList& out);

}  // namespace dem
