#include "bench_case.h"

#include "measurements.h"

namespace dem {

System makeBenchParticles(const Packing& packing, const BenchCaseParams& params) {
  LinearSpringParams law;
  law.stiffness_mode = LinearSpringParams::StiffnessMode::Constant;
  law.constant_normal_stiffness = params.stiffness;
  law.normal_to_shear_ratio = 1.0;
  law.friction = params.friction;

  SystemParams sp;
  sp.skin = params.skin;
  sp.mass_scale = 1.0;
  sp.local_damping = 0.0;
  System system(linearSpringLaw(law), sp);

  for (const Sphere& s : packing.spheres) {
    NewParticle p;
    p.position = s.centre;
    p.radius = s.radius;
    p.density = params.density;
    system.addParticle(p);
  }
  return system;
}

System makeBenchSystem(const Packing& packing, const BenchCaseParams& params) {
  System system = makeBenchParticles(packing, params);
  const Eigen::Vector3d& lo = packing.box.lo;
  const Eigen::Vector3d& hi = packing.box.hi;
  auto add = [&](const char* name, const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
    return system.addWall(Wall::plane(name, point, normal).withMaterial(params.stiffness, params.friction));
  };
  add("x-", lo, Eigen::Vector3d::UnitX());
  add("x+", hi, -Eigen::Vector3d::UnitX());
  add("y-", lo, Eigen::Vector3d::UnitY());
  add("y+", hi, -Eigen::Vector3d::UnitY());
  add("z-", lo, Eigen::Vector3d::UnitZ());
  const std::size_t top = add("z+", hi, -Eigen::Vector3d::UnitZ());
  system.walls()[top].velocity = Eigen::Vector3d(0.0, 0.0, -params.top_wall_speed);

  system.setTimeStep(params.time_step);
  return system;
}

double contactsPerParticle(System& system) {
  system.computeForces();
  return coordination(system).mean;
}

}  // namespace dem
