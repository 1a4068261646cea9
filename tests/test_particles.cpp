// The particle store: schema, derived fields, ids through reordering and deletion.
#include <gtest/gtest.h>

#include "measurements.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

TEST(ParticleStore, SchemaColumnsCoverEveryRealComponentOnce) {
  int expected = 0;
  for (const FieldSpec& f : kParticleFields) {
    EXPECT_EQ(fieldSpec(f.field).name, f.name);
    if (f.type == FieldType::Float64) {
      EXPECT_EQ(ParticleStore::firstColumn(f.field), expected);
      expected += f.components;
    }
  }
  ParticleStore store;
  EXPECT_EQ(static_cast<int>(store.columnCount()), expected);
}

TEST(ParticleStore, ColumnsAreCacheLineAligned) {
  ParticleStore store;
  for (int k = 0; k < 10; ++k) store.add({Eigen::Vector3d(k, 0, 0), 1e-4, kDensity});
  for (std::size_t c = 0; c < store.columnCount(); ++c)
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(store.rawColumn(c).data()) % kFieldAlignment, 0u);
}

TEST(ParticleStore, MassAndInertiaFollowRadiusDensityAndScaling) {
  ParticleStore store;
  const double r = 2e-4, scale = 1e4;
  store.add({Eigen::Vector3d::Zero(), r, kDensity}, scale);
  const double m = kDensity * 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(store.mass()[0], m, 1e-15 * m);
  EXPECT_NEAR(store.momentOfInertia(0), 0.4 * m * r * r, 1e-15 * m * r * r);
  EXPECT_NEAR(store.invMass()[0], 1.0 / (m * scale), 1e-12 / (m * scale));
  store.applyMassScale(1.0);
  EXPECT_NEAR(store.invMass()[0], 1.0 / m, 1e-12 / m);
}

TEST(ParticleStore, RejectsNonPositiveRadius) {
  ParticleStore store;
  EXPECT_THROW(store.add({Eigen::Vector3d::Zero(), -1e-4, kDensity}), std::invalid_argument);
  EXPECT_THROW(store.add({Eigen::Vector3d::Zero(), 1e-4, 0.0}), std::invalid_argument);
}

TEST(ParticleStore, PermuteMovesEveryFieldAndDeletesTheRest) {
  ParticleStore store;
  for (int k = 0; k < 5; ++k) store.add({Eigen::Vector3d(k, 2 * k, 3 * k), 1e-4 * (k + 1), kDensity});
  const std::vector<std::int32_t> new_to_old{4, 0, 2};
  store.permute(new_to_old);
  ASSERT_EQ(store.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const int old = new_to_old[i];
    EXPECT_EQ(store.ids()[i], old);
    EXPECT_EQ(store.pos(1)[i], 2.0 * old);
    EXPECT_EQ(store.radius()[i], 1e-4 * (old + 1));
  }
  // New ids never reuse deleted ones.
  EXPECT_EQ(static_cast<std::int64_t>(store.add({Eigen::Vector3d::Zero(), 1e-4, kDensity})), 3);
  EXPECT_EQ(store.ids()[3], 5);
}

TEST(System, DeletingParticlesKeepsTheOthersContactHistory) {
  // A sheared stick contact between particles 1 and 2; deleting 0 and 3 around
  // them must not change its tangential force.
  auto build = [](bool delete_bystanders) {
    System s = makeSystem(sandLaw(10.0));
    const double r = 1e-4, overlap = 1e-7;
    s.addParticle({Eigen::Vector3d(-1e-3, 0, 0), r, kDensity});
    s.addParticle({Eigen::Vector3d::Zero(), r, 1e12, Eigen::Vector3d::Zero(), flag::kRotationLocked});
    s.addParticle(
        {Eigen::Vector3d(0, 0, 2 * r - overlap), r, 1e12, Eigen::Vector3d(1e-3, 0, 0), flag::kRotationLocked});
    s.addParticle({Eigen::Vector3d(1e-3, 0, 0), r, kDensity});
    s.setTimeStep(1e-7);
    s.run(20);
    if (delete_bystanders) {
      const std::vector<std::int64_t> doomed{0, 3};
      s.removeParticles(doomed);
    }
    s.run(20);
    return netForce(s, indexOfId(s.particles(), 1)).x();
  };
  const double kept = build(false), after_delete = build(true);
  EXPECT_GT(kept, 0.0);
  EXPECT_NEAR(after_delete, kept, 1e-12 * kept);
}
