#include "apparatus.h"

#include <stdexcept>
#include <string>

namespace dem {

namespace {
void checkSize(double radius, double height) {
  if (!(radius > 0.0) || !(height > 0.0))
    throw std::invalid_argument("apparatus radius and height must be positive (m)");
}

// A bottom cap at z = 0 and a top cap at z = height, discs twice the apparatus
// radius wide (so a widening lateral wall or a ring moving sideways stays covered).
void addCaps(System& system, const std::string& bottom_name, const std::string& top_name, double radius, double height,
             const WallMaterial& m, std::size_t& bottom, std::size_t& top) {
  bottom = system.addWall(Wall::plane(bottom_name, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())
                              .withMaterial(m.stiffness, m.friction)
                              .boundedByDisc(2.0 * radius));
  top = system.addWall(Wall::plane(top_name, Eigen::Vector3d(0, 0, height), -Eigen::Vector3d::UnitZ())
                           .withMaterial(m.stiffness, m.friction)
                           .boundedByDisc(2.0 * radius));
}
}  // namespace

TriaxialCell TriaxialCell::build(System& system, double radius, double height, const WallMaterial& platens,
                                 const WallMaterial& lateral_wall) {
  checkSize(radius, height);
  TriaxialCell cell;
  cell.radius = radius;
  cell.height = height;
  addCaps(system, "bottom_platen", "top_platen", radius, height, platens, cell.bottom, cell.top);
  cell.lateral = system.addWall(Wall::cylinder("lateral", Eigen::Vector3d::Zero(), radius, -height, 2.0 * height)
                                    .withMaterial(lateral_wall.stiffness, lateral_wall.friction));
  return cell;
}

double TriaxialCell::specimenHeight(const System& system) const {
  return system.walls()[top].origin.z() - system.walls()[bottom].origin.z();
}

Region TriaxialCell::specimenRegion(const System& system) const {
  const auto& w = system.walls();
  return Region::cylinder(0.0, 0.0, w[lateral].radius, w[bottom].origin.z(), w[top].origin.z());
}

NgiStack NgiStack::build(System& system, double radius, double height, int ring_count, const WallMaterial& caps,
                         const WallMaterial& ring_wall) {
  checkSize(radius, height);
  if (ring_count < 1)
    throw std::invalid_argument("an NGI stack needs at least one ring, got " + std::to_string(ring_count));
  NgiStack stack;
  stack.radius = radius;
  stack.height = height;
  addCaps(system, "bottom", "top", radius, height, caps, stack.bottom, stack.top);
  const double ring_height = height / ring_count;
  for (int k = 0; k < ring_count; ++k) {
    const double z_lo = k == 0 ? -height : k * ring_height;  // the bottom ring reaches below the base
    const double z_hi = k == ring_count - 1 ? 3.0 * height : (k + 1) * ring_height;
    stack.rings.push_back(
        system.addWall(Wall::cylinder("ring" + std::to_string(k), Eigen::Vector3d::Zero(), radius, z_lo, z_hi)
                           .withMaterial(ring_wall.stiffness, ring_wall.friction)
                           .inStack(0)));
  }
  return stack;
}

double NgiStack::specimenHeight(const System& system) const {
  return system.walls()[top].origin.z() - system.walls()[bottom].origin.z();
}

Region NgiStack::specimenRegion(const System& system) const {
  const auto& w = system.walls();
  return Region::cylinder(0.0, 0.0, radius, w[bottom].origin.z(), w[top].origin.z());
}

}  // namespace dem
