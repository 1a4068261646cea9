#include "loading_rate.h"

#include <algorithm>
#include <cmath>

namespace dem {

double meanDiameter(const ParticleStore& p) {
  double sum = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) sum += 2.0 * p.radius()[i];
  return p.size() > 0 ? sum / static_cast<double>(p.size()) : 0.0;
}

double inertialNumber(const System& system, double strain_rate, double stress) {
  const ParticleStore& p = system.particles();
  if (p.size() == 0) return 0.0;
  constexpr double kPi = 3.14159265358979323846;
  const double r = p.radius()[0];
  const double scaled_density = p.mass()[0] * system.massScale() / (4.0 / 3.0 * kPi * r * r * r);
  return strain_rate * meanDiameter(p) * std::sqrt(scaled_density / stress);
}

double servoSpeedLimit(const System& system) {
  const ParticleStore& p = system.particles();
  if (p.size() == 0) return 0.0;
  double r_min = p.radius()[0];
  for (std::size_t i = 1; i < p.size(); ++i) r_min = std::min(r_min, p.radius()[i]);
  return 0.01 * r_min / system.timeStep();
}

}  // namespace dem
