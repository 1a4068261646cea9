#include "health.h"

#include <cmath>
#include <sstream>

namespace dem {

std::optional<BlowUp> findBlowUp(const System& system, double max_overlap) {
  const ParticleStore& p = system.particles();
  const std::size_t n = p.size();
  for (std::size_t i = 0; i < n; ++i) {
    bool finite = true;
    for (int c = 0; c < 3; ++c) finite = finite && std::isfinite(p.pos(c)[i]) && std::isfinite(p.vel(c)[i]);
    if (!finite) {
      BlowUp b;
      b.particle_id = p.ids()[i];
      std::ostringstream s;
      s << "particle " << b.particle_id << " has a non-finite position or velocity";
      b.what = s.str();
      return b;
    }
  }
  if (!system.neighboursCurrent()) return std::nullopt;
  const PairList& pairs = system.pairs();
  double worst = 0.0;
  std::size_t worst_k = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto i = static_cast<std::size_t>(pairs.first[k]), j = static_cast<std::size_t>(pairs.second[k]);
    const double dx = p.pos(0)[i] - p.pos(0)[j], dy = p.pos(1)[i] - p.pos(1)[j], dz = p.pos(2)[i] - p.pos(2)[j];
    const double ri = p.radius()[i], rj = p.radius()[j];
    const double overlap = ri + rj - std::sqrt(dx * dx + dy * dy + dz * dz);
    const double ratio = overlap / std::min(ri, rj);
    if (ratio > worst) worst = ratio, worst_k = k;
  }
  if (worst <= max_overlap) return std::nullopt;
  BlowUp b;
  b.kind = BlowUp::Kind::Overlap;
  b.value = worst;
  const auto i = static_cast<std::size_t>(pairs.first[worst_k]), j = static_cast<std::size_t>(pairs.second[worst_k]);
  b.particle_id = p.ids()[i];
  std::ostringstream s;
  s << "particles " << p.ids()[i] << " and " << p.ids()[j] << " overlap by " << worst
    << " of the smaller radius (bound " << max_overlap << ")";
  b.what = s.str();
  return b;
}

}  // namespace dem
