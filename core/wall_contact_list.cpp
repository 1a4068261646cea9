#include "wall_contact_list.h"

#include <algorithm>
#include <limits>

namespace dem {

namespace {
// Whether sphere i's surface is within `reach` of the wall's.
bool withinReach(const ParticleStore& p, const Wall& wall, std::size_t i, double reach) {
  const double r = p.radius()[i];
  const WallGap gap = wallGap(wall, p.position(i), r, reach);
  return gap.applies && gap.distance < r + reach;
}

// How far a sphere of radius r not within `reach` of the wall (its gap for
// that reach) and the wall must move towards each other before they can
// touch: its surface's distance from the wall, or `reach` where the sphere
// lies beyond the wall's extent (the extent tests move no faster than the
// sphere and the wall).
double clearanceBeyond(const WallGap& gap, double r, double reach) {
  return gap.applies ? std::max(reach, gap.distance - r) : reach;
}
}  // namespace

void buildWallCandidateList(const ParticleStore& particles, std::span<const Wall> walls, double skin,
                            WallCandidateList& out) {
  const std::size_t n = particles.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);
  // Where each particle's candidates start, for this build only.
  AlignedVector<std::int32_t> start(n + 1, 0);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t count = 0;
    for (const Wall& wall : walls) count += withinReach(particles, wall, static_cast<std::size_t>(i), skin) ? 1 : 0;
    start[static_cast<std::size_t>(i) + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  const std::size_t count = static_cast<std::size_t>(start[n]);
  out.particle.resize(count);
  out.wall.resize(count);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::size_t k = static_cast<std::size_t>(start[static_cast<std::size_t>(i)]);
    for (std::size_t w = 0; w < walls.size(); ++w) {
      if (!withinReach(particles, walls[w], static_cast<std::size_t>(i), skin)) continue;
      out.particle[k] = static_cast<std::int32_t>(i);
      out.wall[k++] = static_cast<std::int32_t>(w);
    }
  }
}

void buildWallContactList(const ParticleStore& particles, std::span<const Wall> walls,
                          const WallCandidateList& candidates, double gap, int history_size,
                          std::span<const std::int32_t> new_to_old, const WallContactList& previous,
                          WallContactList& out) {
  const std::size_t n = particles.size();
  const std::size_t candidate_count = candidates.size();
  const std::ptrdiff_t cc = static_cast<std::ptrdiff_t>(candidate_count);
  std::vector<std::uint8_t> is_close(candidate_count);
  std::vector<double> clearance(candidate_count);  // of the candidates left out
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t k = 0; k < cc; ++k) {
    const std::size_t c = static_cast<std::size_t>(k);
    const Wall& wall = walls[static_cast<std::size_t>(candidates.wall[c])];
    const std::size_t i = static_cast<std::size_t>(candidates.particle[c]);
    const double r = particles.radius()[i];
    const WallGap g = wallGap(wall, particles.position(i), r, gap);
    is_close[c] = g.applies && g.distance < r + gap;  // withinReach, with the gap kept
    if (!is_close[c]) clearance[c] = clearanceBeyond(g, r, gap);
  }
  out.least_clearance.assign(walls.size(), std::numeric_limits<double>::infinity());
  for (std::size_t c = 0; c < candidate_count; ++c) {
    double& least = out.least_clearance[static_cast<std::size_t>(candidates.wall[c])];
    if (!is_close[c]) least = std::min(least, clearance[c]);
  }
  // Rows in the candidates' order; a few thousand entries, in one pass.
  out.row_start.assign(n + 1, 0);
  for (std::size_t c = 0; c < candidate_count; ++c)
    out.row_start[static_cast<std::size_t>(candidates.particle[c]) + 1] += is_close[c];
  for (std::size_t i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  const std::size_t entries = static_cast<std::size_t>(out.row_start[n]);
  out.wall.resize(entries);
  std::vector<std::int32_t> entry_particle(entries);
  for (std::size_t c = 0, e = 0; c < candidate_count; ++c) {
    if (!is_close[c]) continue;
    entry_particle[e] = candidates.particle[c];
    out.wall[e++] = candidates.wall[c];
  }

  out.history.assign(static_cast<std::size_t>(history_size), AlignedVector<double>(entries, 0.0));
  for (int c = 0; c < 3; ++c) {
    out.force[c].assign(entries, 0.0);
    out.moment[c].assign(entries, 0.0);
  }
  out.stiffness.assign(entries, 0.0);
  out.normal_force.assign(entries, 0.0);
  const bool has_past = previous.size() > 0 && static_cast<int>(previous.history.size()) == history_size;
  if (!has_past) return;
  const std::ptrdiff_t ee = static_cast<std::ptrdiff_t>(entries);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t k = 0; k < ee; ++k) {
    const std::size_t to = static_cast<std::size_t>(k);
    const std::int32_t i = entry_particle[to];
    const std::int32_t old_i = new_to_old.empty() ? i : new_to_old[static_cast<std::size_t>(i)];
    if (old_i < 0) continue;  // added since the last build
    const std::size_t old_row = static_cast<std::size_t>(old_i);
    for (std::int32_t o = previous.row_start[old_row]; o < previous.row_start[old_row + 1]; ++o) {
      const std::size_t from = static_cast<std::size_t>(o);
      if (previous.wall[from] != out.wall[to]) continue;
      for (int h = 0; h < history_size; ++h)
        out.history[static_cast<std::size_t>(h)][to] = previous.history[static_cast<std::size_t>(h)][from];
      // The last force too, so that measurements between steps still see it.
      for (int c = 0; c < 3; ++c) {
        out.force[c][to] = previous.force[c][from];
        out.moment[c][to] = previous.moment[c][from];
      }
      out.stiffness[to] = previous.stiffness[from];
      out.normal_force[to] = previous.normal_force[from];
    }
  }
}

}  // namespace dem
