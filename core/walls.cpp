#include "walls.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dem {

Wall Wall::plane(std::string name, const Eigen::Vector3d& point, const Eigen::Vector3d& inward_normal) {
  const double len = inward_normal.norm();
  if (!(len > 0.0)) throw std::invalid_argument("wall '" + name + "': plane normal must be non-zero");
  Wall w;
  w.name = std::move(name);
  w.shape = WallShape::Plane;
  w.origin = point;
  w.normal = inward_normal / len;
  return w;
}

Wall Wall::cylinder(std::string name, const Eigen::Vector3d& axis_point, double radius_m, double z_min_m,
                    double z_max_m) {
  if (!(radius_m > 0.0)) throw std::invalid_argument("wall '" + name + "': cylinder radius must be positive");
  if (!(z_max_m > z_min_m)) throw std::invalid_argument("wall '" + name + "': cylinder needs z_max > z_min");
  Wall w;
  w.name = std::move(name);
  w.shape = WallShape::Cylinder;
  w.origin = axis_point;
  w.radius = radius_m;
  w.z_min = z_min_m;
  w.z_max = z_max_m;
  return w;
}

Wall& Wall::withMaterial(double wall_stiffness, double wall_friction) {
  if (!(wall_stiffness > 0.0)) throw std::invalid_argument("wall '" + name + "': stiffness must be positive");
  if (!(wall_friction >= 0.0)) throw std::invalid_argument("wall '" + name + "': friction must be >= 0");
  stiffness = wall_stiffness;
  friction = wall_friction;
  return *this;
}

Wall& Wall::boundedByDisc(double radius_m) {
  bound = PlaneBound::Disc;
  disc_radius = radius_m;
  return *this;
}

Wall& Wall::boundedByRectangle(const Eigen::Vector3d& u, double half_u_m, const Eigen::Vector3d& v, double half_v_m) {
  bound = PlaneBound::Rectangle;
  u_axis = u.normalized();
  v_axis = v.normalized();
  half_u = half_u_m;
  half_v = half_v_m;
  return *this;
}

Wall& Wall::inStack(int stack_id) {
  if (shape != WallShape::Cylinder) throw std::invalid_argument("wall '" + name + "': only cylinders form a stack");
  if (stack_id < 0) throw std::invalid_argument("wall '" + name + "': a stack id must be >= 0");
  stack = stack_id;
  return *this;
}

double Wall::stepTravel(double dt) const {
  double travel = velocity.norm() * dt;
  if (shape == WallShape::Cylinder) travel += std::abs(radial_velocity) * dt;
  return travel;
}

void Wall::advance(double dt) {
  const double travel = stepTravel(dt);
  origin += velocity * dt;
  if (shape == WallShape::Cylinder) {
    radius += radial_velocity * dt;
    z_min += velocity.z() * dt;
    z_max += velocity.z() * dt;
  }
  travel_since_build += travel;
  travel_since_refresh += travel;
}

WallGap wallGap(const Wall& wall, const Eigen::Vector3d& centre, double radius, double reach) {
  if (wall.shape == WallShape::Plane) return planeGap(wall, centre, reach);
  WallGap gap;
  gap.surface_velocity = wall.velocity;
  // Inside of a vertical band: its face beside it, its rim above or below.
  if (centre.z() < wall.z_min - radius - reach || centre.z() > wall.z_max + radius + reach) return gap;
  const double dx = centre.x() - wall.origin.x();
  const double dy = centre.y() - wall.origin.y();
  const double rho = std::sqrt(dx * dx + dy * dy);
  // A sphere exactly on the axis touches nothing; pick any direction to stay finite.
  const Eigen::Vector3d radial = rho > 0.0 ? Eigen::Vector3d(dx / rho, dy / rho, 0.0) : Eigen::Vector3d::UnitX();
  gap.surface_velocity = wall.velocity + wall.radial_velocity * radial;
  gap.applies = true;
  const double z_rim = std::clamp(centre.z(), wall.z_min, wall.z_max);
  const double dz = z_rim - centre.z();  // 0 beside the band
  if (dz == 0.0) {
    gap.distance = wall.radius - rho;
    gap.normal = radial;
  } else if (rho < wall.radius) {
    // The inner edge of the rim, the closest point of the band.
    const Eigen::Vector3d to_edge = (wall.radius - rho) * radial + Eigen::Vector3d(0.0, 0.0, dz);
    gap.distance = to_edge.norm();
    gap.normal = to_edge / gap.distance;
  } else {
    // Outside the radius (a neighbouring ring protrudes outwards here): the end face.
    gap.distance = std::abs(dz);
    gap.normal = Eigen::Vector3d(0.0, 0.0, dz > 0.0 ? 1.0 : -1.0);
  }
  return gap;
}

namespace {
// Whether ring o, at gap `other`, takes the sphere from ring w of the same
// stack, at gap `gap`: the closer ring wins, a tie goes to the lower index.
bool takesOver(const WallGap& other, std::size_t o, const WallGap& gap, std::size_t w) {
  return other.applies && (other.distance < gap.distance || (other.distance == gap.distance && o < w));
}
}  // namespace

WallGap contactGap(std::span<const Wall> walls, std::span<const std::int32_t> candidates, std::size_t w,
                   const Eigen::Vector3d& centre, double radius) {
  WallGap gap = wallGap(walls[w], centre, radius, 0.0);
  const int stack = walls[w].stack;
  if (!gap.applies || stack < 0) return gap;
  for (const std::int32_t candidate : candidates) {
    const std::size_t o = static_cast<std::size_t>(candidate);
    if (o == w || walls[o].stack != stack) continue;
    if (takesOver(wallGap(walls[o], centre, radius, 0.0), o, gap, w)) {
      gap.applies = false;
      return gap;
    }
  }
  return gap;
}

void contactGaps(std::span<const Wall> walls, std::span<const std::int32_t> row, const Eigen::Vector3d& centre,
                 double radius, std::span<WallGap> out) {
  const std::size_t k = row.size();
  for (std::size_t a = 0; a < k; ++a) out[a] = wallGap(walls[static_cast<std::size_t>(row[a])], centre, radius, 0.0);
  // A ring yields to a closer ring of its stack (ties to the lower wall
  // index), as in contactGap. Clearing a ring's flag at once changes no other
  // verdict: whatever beat it also beats every ring it beats, and the closest
  // ring of a stack, which beats them all, is never cleared.
  for (std::size_t a = 0; a < k; ++a) {
    const std::size_t w = static_cast<std::size_t>(row[a]);
    const int stack = walls[w].stack;
    if (!out[a].applies || stack < 0) continue;
    for (std::size_t b = 0; b < k; ++b) {
      const std::size_t o = static_cast<std::size_t>(row[b]);
      if (o == w || walls[o].stack != stack) continue;
      if (takesOver(out[b], o, out[a], w)) {
        out[a].applies = false;
        break;
      }
    }
  }
}

}  // namespace dem
