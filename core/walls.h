// Rigid walls: planes (infinite, or bounded to a disc or a rectangle) and the
// inside of vertical cylinders (a full lateral wall, or a short ring of the NGI
// stack; the rings of one stack form one surface). Walls move with a velocity
// set from outside (a protocol or a servo); they are not integrated from
// forces. Each wall reports what the particles exert on it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <span>
#include <string>
#include <vector>

namespace dem {

enum class WallShape { Plane, Cylinder };
enum class PlaneBound { None, Disc, Rectangle };

struct Wall {
  std::string name;
  WallShape shape = WallShape::Plane;

  // Plane: a point on it and the unit normal pointing towards the particles.
  // Cylinder: a point on the axis (the axis is vertical, along z).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();

  // Bounded planes: contact only where the sphere centre projects inside the
  // disc (radius about origin) or the rectangle (half extents along u and v).
  PlaneBound bound = PlaneBound::None;
  double disc_radius = 0.0;                           // m
  Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();  // in-plane unit axis
  Eigen::Vector3d v_axis = Eigen::Vector3d::UnitY();
  double half_u = 0.0, half_v = 0.0;  // m

  // Cylinder: a band of inner radius `radius` between z_min and z_max, solid
  // outwards of it. A sphere whose centre lies beside the band touches its inner
  // face; one above or below it touches its rim (the inner edge, or the end
  // face when the centre is outside the radius).
  double radius = 0.0;                   // m
  double z_min = -1e300, z_max = 1e300;  // m
  // Cylinders with the same stack id (>= 0) are one surface, as the rings of an
  // NGI stack: a sphere touches it once, at the ring whose band is closest. When
  // the rings are offset by shear, a sphere crossing from one ring to the next
  // so meets the protruding rim first and the force stays continuous.
  int stack = -1;

  // Contact material of the wall.
  double stiffness = 0.0;  // N/m, normal stiffness of the wall (see the contact law for its use)
  double friction = 0.0;   // Coulomb coefficient against particles

  // Motion, set by whoever drives the wall.
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s, rigid translation
  double radial_velocity = 0.0;                        // m/s, cylinders only: d(radius)/dt

  // Reported after every step (force and moment the particles exert on the
  // wall; moment about origin).
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // N m
  // Sum of the contacts' normal forces pressing on the wall's surface (N):
  // divided by the area, the wall's mean normal stress. For a cylinder the net
  // `force` cancels round the axis; this does not.
  double normal_force = 0.0;
  int contact_count = 0;
  double contact_stiffness_sum = 0.0;  // N/m, sum of contact normal stiffnesses (servo gain)

  // Distance the wall surface has moved since the last neighbour build, and
  // since the last refresh of the wall contact list (wall_contact_list.h).
  double travel_since_build = 0.0;    // m
  double travel_since_refresh = 0.0;  // m

  static Wall plane(std::string name, const Eigen::Vector3d& point, const Eigen::Vector3d& inward_normal);
  static Wall cylinder(std::string name, const Eigen::Vector3d& axis_point, double radius, double z_min, double z_max);
  Wall& withMaterial(double wall_stiffness, double wall_friction);
  Wall& boundedByDisc(double radius_m);
  Wall& boundedByRectangle(const Eigen::Vector3d& u, double half_u_m, const Eigen::Vector3d& v, double half_v_m);
  Wall& inStack(int stack_id);

  // How far one step of its velocities moves the wall's surface at most, m.
  double stepTravel(double dt) const;
  // Moves the wall by one step of its velocities.
  void advance(double dt);
};

// Where a sphere touches a wall, if it is within reach.
struct WallGap {
  bool applies = false;   // the sphere is within the wall's extent (and, in a stack, this ring is the closest)
  double distance = 0.0;  // m, centre to wall surface (negative: centre beyond the wall)
  // Defined even when the wall does not apply, so that a law evaluated on a
  // non-contact multiplies finite numbers by zero.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();           // unit, from the sphere centre towards the wall
  Eigen::Vector3d surface_velocity = Eigen::Vector3d::Zero();  // m/s, velocity of the wall surface at the contact
};

// The wall on its own: a sphere of `radius` at `centre`, counted within the
// wall's extent when it could come within `reach` of touching (0 for contact).
WallGap wallGap(const Wall& wall, const Eigen::Vector3d& centre, double radius, double reach);

// wallGap of a plane. Inline: the particle pass calls it for most wall
// contacts, and a call returning the gap through memory cost more than the
// arithmetic.
inline WallGap planeGap(const Wall& wall, const Eigen::Vector3d& centre, double reach) {
  WallGap gap;
  gap.surface_velocity = wall.velocity;
  const Eigen::Vector3d rel = centre - wall.origin;
  gap.distance = rel.dot(wall.normal);
  gap.normal = -wall.normal;
  if (wall.bound == PlaneBound::Disc) {
    const Eigen::Vector3d in_plane = rel - gap.distance * wall.normal;
    // The root only near the rim: a sphere well inside (by more than any
    // rounding of the squares) is inside by the exact test too, and the root
    // and the branch waiting on it were a fifth of the wall pass's inputs in
    // the cyclic case (its caps are discs).
    const double limit = wall.disc_radius + reach, d2 = in_plane.squaredNorm();
    if (d2 > limit * limit * (1.0 - 1e-12) && std::sqrt(d2) > limit) return gap;
  } else if (wall.bound == PlaneBound::Rectangle) {
    if (std::abs(rel.dot(wall.u_axis)) > wall.half_u + reach || std::abs(rel.dot(wall.v_axis)) > wall.half_v + reach)
      return gap;
  }
  gap.applies = true;
  return gap;
}

// The contact wall w makes with the sphere: wallGap, except that a ring of a
// stack does not apply when another ring of the stack among `candidates` (the
// sphere's wall entries, which hold every wall it touches) is closer. Ties go to
// the lower wall index, so the choice does not depend on the order of entries.
// The distance to a union of rings is the least of theirs, so the force stays
// continuous; in the corner under a protruding rim only the deeper ring pushes.
WallGap contactGap(std::span<const Wall> walls, std::span<const std::int32_t> candidates, std::size_t w,
                   const Eigen::Vector3d& centre, double radius);

// contactGap of every entry of a sphere's wall row at once (out[a] for the
// wall row[a]), computing each wall's gap once rather than once for every ring
// of its stack. Same values as contactGap, entry by entry. out holds row.size().
void contactGaps(std::span<const Wall> walls, std::span<const std::int32_t> row, const Eigen::Vector3d& centre,
                 double radius, std::span<WallGap> out);

}  // namespace dem
