// The particle store: schema, derived fields, ids through reordering and deletion.
#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "aligned_vector.h"
#include "measurements.h"
#include "pair_list.h"
#include "test_support.h"

using namespace dem;
using namespace dem::testing;

// Every real component of the schema has a place of its own in the records:
// writing one column and reading all back changes that column only.
TEST(ParticleStore, EverySchemaColumnHasItsOwnPlace) {
  ParticleStore store;
  for (int k = 0; k < 5; ++k) store.add({Eigen::Vector3d(k, 0, 0), 1e-4, kDensity});
  std::vector<std::pair<ParticleField, int>> columns;
  for (const FieldSpec& f : kParticleFields) {
    EXPECT_EQ(fieldSpec(f.field).name, f.name);
    if (f.type == FieldType::Float64)
      for (int c = 0; c < f.components; ++c) columns.emplace_back(f.field, c);
  }
  ASSERT_EQ(columns.size(), 13u);
  for (std::size_t a = 0; a < columns.size(); ++a) {
    const std::vector<double> marks = {100.0 + a, 200.0 + a, 300.0 + a, 400.0 + a, 500.0 + a};
    store.assignColumn(columns[a].first, columns[a].second, marks);
  }
  for (std::size_t a = 0; a < columns.size(); ++a) {
    const std::vector<double> expected = {100.0 + a, 200.0 + a, 300.0 + a, 400.0 + a, 500.0 + a};
    EXPECT_EQ(store.copyColumn(columns[a].first, columns[a].second), expected) << "column " << a;
  }
  // The named accessors read the same places.
  EXPECT_EQ(store.pos(1)[2], 300.0 + 1);
  EXPECT_EQ(store.radius()[4], 500.0 + 9);
  EXPECT_EQ(store.invMass()[0], 100.0 + 11);
  EXPECT_EQ(store.angVel(2)[3], 400.0 + 8);
  EXPECT_EQ(store.invInertia()[1], 200.0 + 12);
  EXPECT_THROW(store.assignColumn(ParticleField::Radius, 0, std::vector<double>(4, 1.0)), std::invalid_argument);
}

TEST(ParticleStore, ArraysAreCacheLineAlignedAndRecordsWhole) {
  ParticleStore store;
  for (int k = 0; k < 10; ++k) store.add({Eigen::Vector3d(k, 0, 0), 1e-4, kDensity});
  for (std::size_t c = 0; c < ParticleStore::kArrayCount; ++c)
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(store.rawArray(c).data()) % kFieldAlignment, 0u);
  // A record is one aligned 32-byte load.
  EXPECT_EQ(store.rawArray(0).size(), kRecordWidth * store.size());
  EXPECT_EQ(store.positionRecords()[kRecordWidth * 7], 7.0);
  EXPECT_EQ(store.positionRecords()[kRecordWidth * 7 + 3], 1e-4);
}

// Arrays of several megabytes start on a huge page (so the kernel can back
// them with huge pages); smaller ones on a cache line. Growing across the
// threshold and shrinking back frees each block with the alignment it was
// allocated with (AddressSanitizer checks the pairing).
TEST(AlignedVector, LargeArraysStartOnAHugePageSmallOnesOnACacheLine) {
  const auto address = [](const auto& v) { return reinterpret_cast<std::uintptr_t>(v.data()); };
  AlignedVector<double> small(1000, 1.0);
  EXPECT_EQ(address(small) % kFieldAlignment, 0u);
  AlignedVector<double> large(kHugePageArrayBytes / sizeof(double), 2.0);
  EXPECT_EQ(address(large) % kHugePage, 0u);
  EXPECT_EQ(large.back(), 2.0);
  for (int round = 0; round < 3; ++round) {
    small.resize(2 * kHugePageArrayBytes / sizeof(double), 3.0);
    EXPECT_EQ(address(small) % kHugePage, 0u);
    small.resize(10);
    small.shrink_to_fit();
    EXPECT_EQ(address(small) % kFieldAlignment, 0u);
    EXPECT_EQ(small[9], 1.0);
  }
}

// The fill-later arrays (the force list's) take the same storage; only a
// resize without a value skips the zero fill. Values given are still written,
// and growing keeps what was there.
TEST(FillLaterVector, KeepsTheAlignmentAndWritesEveryValueGiven) {
  const auto address = [](const auto& v) { return reinterpret_cast<std::uintptr_t>(v.data()); };
  FillLaterVector<double> small(1000, 1.5);
  EXPECT_EQ(address(small) % kFieldAlignment, 0u);
  EXPECT_EQ(small[999], 1.5);
  FillLaterVector<double> large;
  large.resize(kHugePageArrayBytes / sizeof(double));
  EXPECT_EQ(address(large) % kHugePage, 0u);
  large.assign(large.size(), -2.0);
  large.resize(large.size() + 1000);
  EXPECT_EQ(large.front(), -2.0);
  EXPECT_EQ(large[kHugePageArrayBytes / sizeof(double) - 1], -2.0);
  large.resize(large.size() + 10, 4.0);
  EXPECT_EQ(large.back(), 4.0);
  const FillLaterVector<PairResult> copied(3, PairResult{{1.0, 2.0, 3.0}, {4.0, 5.0, 6.0}});
  EXPECT_EQ(copied[2].arm[2], 6.0);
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

// Ids are held in 32 bits: the particle that would get id 2^31 is refused,
// with a message, and the store is left as it was.
TEST(ParticleStore, RefusesAParticleBeyondTheLastId) {
  ParticleStore store;
  store.setNextId(std::numeric_limits<std::int32_t>::max());
  store.add({.radius = 1e-4, .density = 2650.0});
  EXPECT_EQ(store.ids()[0], std::numeric_limits<std::int32_t>::max());
  try {
    store.add({.radius = 1e-4, .density = 2650.0});
    FAIL() << "a particle beyond id 2^31 - 1 was added";
  } catch (const std::length_error& e) {
    EXPECT_NE(std::string(e.what()).find("2^31"), std::string::npos) << e.what();
  }
  EXPECT_EQ(store.size(), 1u);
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
