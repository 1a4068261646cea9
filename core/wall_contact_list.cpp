#include "wall_contact_list.h"

namespace dem {

namespace {
template <class Visit>
void forEachWallInReach(const ParticleStore& p, std::span<const Wall> walls, double skin, std::size_t i,
                        Visit&& visit) {
  const Eigen::Vector3d centre = p.position(i);
  const double r = p.radius()[i];
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const WallGap gap = wallGap(walls[w], centre, r, skin);
    if (gap.applies && gap.distance < r + skin) visit(static_cast<std::int32_t>(w));
  }
}
}  // namespace

void buildWallContactList(const ParticleStore& particles, std::span<const Wall> walls, double skin, int history_size,
                          std::span<const std::int32_t> new_to_old, const WallContactList& previous,
                          WallContactList& out) {
  const std::size_t n = particles.size();
  const std::ptrdiff_t nn = static_cast<std::ptrdiff_t>(n);
  out.row_start.assign(n + 1, 0);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t count = 0;
    forEachWallInReach(particles, walls, skin, static_cast<std::size_t>(i), [&](std::int32_t) { ++count; });
    out.row_start[static_cast<std::size_t>(i) + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) out.row_start[i + 1] += out.row_start[i];
  const std::size_t entries = static_cast<std::size_t>(out.row_start[n]);
  out.wall.resize(entries);
  out.history.assign(static_cast<std::size_t>(history_size), AlignedVector<double>(entries, 0.0));
  for (int c = 0; c < 3; ++c) {
    out.force[c].assign(entries, 0.0);
    out.moment[c].assign(entries, 0.0);
  }
  out.stiffness.assign(entries, 0.0);
  out.normal_force.assign(entries, 0.0);
  const bool has_past = previous.size() > 0 && static_cast<int>(previous.history.size()) == history_size;

#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < nn; ++i) {
    std::int32_t k = out.row_start[static_cast<std::size_t>(i)];
    forEachWallInReach(particles, walls, skin, static_cast<std::size_t>(i), [&](std::int32_t w) {
      out.wall[static_cast<std::size_t>(k)] = w;
      const std::int32_t old_i = new_to_old[static_cast<std::size_t>(i)];
      if (has_past && old_i >= 0) {
        for (std::int32_t o = previous.row_start[static_cast<std::size_t>(old_i)];
             o < previous.row_start[static_cast<std::size_t>(old_i) + 1]; ++o) {
          if (previous.wall[static_cast<std::size_t>(o)] != w) continue;
          const std::size_t to = static_cast<std::size_t>(k), from = static_cast<std::size_t>(o);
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
      ++k;
    });
  }
}

}  // namespace dem
