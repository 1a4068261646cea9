#include "specimen.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "measurements.h"
#include "random.h"

namespace dem {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Radii drawn until their volume fills (1 - porosity) of the container, largest first.
std::vector<double> drawRadii(const GrowthParams& p, double container_volume, Random& rng) {
  const double solid_target = (1.0 - p.target_porosity) * container_volume;
  std::vector<double> radii;
  double solid = 0.0;
  while (solid < solid_target) {
    const double r = p.sizes.sample(rng);
    const double v = 4.0 / 3.0 * kPi * r * r * r;
    // Stop at the draw that lands closest to the target volume.
    if (solid + v > solid_target && (solid + v - solid_target) > (solid_target - solid)) break;
    radii.push_back(r);
    solid += v;
  }
  std::sort(radii.begin(), radii.end(), std::greater<>());
  return radii;
}

// Random sequential addition without overlap, on a uniform grid of cells.
class Placer {
 public:
  Placer(const Region& container, double max_radius) : container_(container), cell_(2.0 * max_radius) {
    container.bounds(lo_, hi_);
    for (int c = 0; c < 3; ++c) dims_[c] = std::max(1, static_cast<int>(std::ceil((hi_[c] - lo_[c]) / cell_)));
    cells_.resize(static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2]);
  }

  bool tryPlace(double r, Random& rng, Eigen::Vector3d& out) {
    for (int attempt = 0; attempt < 2000; ++attempt) {
      Eigen::Vector3d x;
      for (int c = 0; c < 3; ++c) x[c] = rng.uniform(lo_[c] + r, hi_[c] - r);
      if (container_.signedDistance(x) > -r || overlapsAny(x, r)) continue;
      insert(x, r);
      out = x;
      return true;
    }
    return false;
  }

 private:
  std::array<int, 3> cellOf(const Eigen::Vector3d& x) const {
    std::array<int, 3> c{};
    for (int q = 0; q < 3; ++q) c[q] = std::clamp(static_cast<int>((x[q] - lo_[q]) / cell_), 0, dims_[q] - 1);
    return c;
  }
  std::size_t index(int a, int b, int c) const {
    return static_cast<std::size_t>(a) +
           static_cast<std::size_t>(dims_[0]) * (b + static_cast<std::size_t>(dims_[1]) * c);
  }
  bool overlapsAny(const Eigen::Vector3d& x, double r) const {
    const auto c = cellOf(x);
    for (int a = std::max(0, c[0] - 1); a <= std::min(dims_[0] - 1, c[0] + 1); ++a)
      for (int b = std::max(0, c[1] - 1); b <= std::min(dims_[1] - 1, c[1] + 1); ++b)
        for (int e = std::max(0, c[2] - 1); e <= std::min(dims_[2] - 1, c[2] + 1); ++e)
          for (std::size_t k : cells_[index(a, b, e)]) {
            const double reach = r + radius_[k];
            if ((centre_[k] - x).squaredNorm() < reach * reach) return true;
          }
    return false;
  }
  void insert(const Eigen::Vector3d& x, double r) {
    const auto c = cellOf(x);
    cells_[index(c[0], c[1], c[2])].push_back(centre_.size());
    centre_.push_back(x);
    radius_.push_back(r);
  }

  const Region& container_;
  double cell_;
  Eigen::Vector3d lo_, hi_;
  std::array<int, 3> dims_{};
  std::vector<std::vector<std::size_t>> cells_;
  std::vector<Eigen::Vector3d> centre_;
  std::vector<double> radius_;
};

void setAllRadii(System& system, const std::vector<double>& final_radius_by_id, double fraction, double density) {
  ParticleStore& p = system.particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    p.setRadius(i, fraction * final_radius_by_id[static_cast<std::size_t>(p.ids()[i])], density, system.massScale());
  system.invalidateNeighbours();
}

}  // namespace

SpecimenReport describeSpecimen(System& system, const Region& container) {
  system.computeForces();
  SpecimenReport r;
  r.particles = system.particles().size();
  r.porosity = porosity(system, container);
  r.mechanical_coordination = coordination(system).mechanical;
  r.fabric = fabricTensor(system);
  r.mean_stress = averageStress(system, container).trace() / 3.0;
  r.unbalanced_ratio = unbalancedForceRatio(system);
  return r;
}

SpecimenReport growSpecimen(System& system, const Region& container, const GrowthParams& p) {
  if (system.particles().size() != 0) throw std::invalid_argument("specimen generation needs an empty system");
  if (!(p.target_porosity > 0.0 && p.target_porosity < 1.0))
    throw std::invalid_argument("target porosity must lie in (0, 1), got " + std::to_string(p.target_porosity));
  if (!(p.initial_size_fraction > 0.0 && p.initial_size_fraction <= 1.0))
    throw std::invalid_argument("initial size fraction must lie in (0, 1]");
  if (p.growth_stages < 1 || p.steps_per_stage < 1)
    throw std::invalid_argument("growth needs >= 1 stage and >= 1 step per stage");

  Random rng(p.seed);
  const std::vector<double> radii = drawRadii(p, container.volume(), rng);
  Placer placer(container, p.initial_size_fraction * p.sizes.maxRadius());
  for (double r : radii) {
    Eigen::Vector3d x;
    if (!placer.tryPlace(p.initial_size_fraction * r, rng, x))
      throw std::runtime_error("specimen generation: no room to place sphere " +
                               std::to_string(system.particles().size()) + " of " + std::to_string(radii.size()) +
                               "; lower the initial size fraction (now " + std::to_string(p.initial_size_fraction) +
                               ")");
    system.addParticle({x, p.initial_size_fraction * r, p.density});
  }
  // Ids are 0..N-1 in drawing order: the final radius of particle id k is radii[k].
  std::uint64_t steps = 0;
  for (int stage = 1; stage <= p.growth_stages; ++stage) {
    const double fraction = p.initial_size_fraction + (1.0 - p.initial_size_fraction) * stage / p.growth_stages;
    setAllRadii(system, radii, fraction, p.density);
    system.useAutomaticTimeStep(p.time_step_safety);
    system.run(static_cast<std::uint64_t>(p.steps_per_stage));
    steps += static_cast<std::uint64_t>(p.steps_per_stage);
  }
  for (int settled = 0; settled < p.max_settle_steps; settled += 200) {
    system.run(200);
    steps += 200;
    if (unbalancedForceRatio(system) < p.settle_unbalanced_ratio) break;
  }
  // Growth is a numerical device: what motion it leaves is not the
  // specimen's. Spins above all: a sphere spun by a rough cap while the
  // spheres grew frictionless keeps its spin (local damping acts only against
  // a torque), and the consolidation's friction would turn it into motion.
  ParticleStore& particles = system.particles();
  for (std::size_t i = 0; i < particles.size(); ++i) {
    particles.setVelocity(i, Eigen::Vector3d::Zero());
    particles.setAngularVelocity(i, Eigen::Vector3d::Zero());
  }
  SpecimenReport report = describeSpecimen(system, container);
  report.steps = steps;
  return report;
}

std::size_t lockRandomRotations(System& system, double fraction, std::uint64_t seed) {
  if (!(fraction >= 0.0 && fraction <= 1.0)) throw std::invalid_argument("locked fraction must lie in [0, 1]");
  ParticleStore& p = system.particles();
  std::vector<std::size_t> by_id(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) by_id[i] = i;
  std::sort(by_id.begin(), by_id.end(), [&](std::size_t a, std::size_t b) { return p.ids()[a] < p.ids()[b]; });
  Random rng(seed);
  std::size_t locked = 0;
  for (std::size_t i : by_id) {
    if (rng.uniform() >= fraction) continue;
    p.flags()[i] |= flag::kRotationLocked;
    p.setAngularVelocity(i, Eigen::Vector3d::Zero());
    ++locked;
  }
  return locked;
}

void unlockRotations(System& system) {
  ParticleStore& p = system.particles();
  for (std::size_t i = 0; i < p.size(); ++i) p.flags()[i] &= ~flag::kRotationLocked;
}

std::size_t loosenByDeletion(System& system, const Region& container, double target_porosity, std::uint64_t seed) {
  const double volume = container.volume();
  const double now = porosity(system, container);
  if (now >= target_porosity) return 0;
  // Solid volume to remove, counted by whole spheres inside the container.
  double excess = (target_porosity - now) * volume;
  Random rng(seed);
  const ParticleStore& p = system.particles();
  std::vector<std::int64_t> ids(p.ids(), p.ids() + p.size());
  std::sort(ids.begin(), ids.end());  // a seeded choice must not depend on storage order
  std::vector<std::int64_t> doomed;
  while (excess > 0.0 && !ids.empty()) {
    const std::size_t pick = static_cast<std::size_t>(rng.below(ids.size()));
    const std::int64_t id = ids[pick];
    ids[pick] = ids.back();
    ids.pop_back();
    std::size_t i = 0;
    while (p.ids()[i] != id) ++i;
    const double r = p.radius()[i];
    excess -= 4.0 / 3.0 * kPi * r * r * r;
    doomed.push_back(id);
  }
  system.removeParticles(doomed);
  return doomed.size();
}

}  // namespace dem
