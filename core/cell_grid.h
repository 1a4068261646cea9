// A spatial hash of particles into cubic cells, built as a counting sort
// (count, exclusive scan, scatter).
//
// Dense-grid buckets are numbered along a Morton (Z-order) curve through the
// cells, so that particles sorted by bucket keep neighbours in all three
// directions close in memory, at any size; but for a zone of layers either
// side of the middle plane across the longest axis, which is numbered layer
// by layer (numberCells).
//
// Cells cover the particles' bounding box. When that box holds few enough
// cells, each cell has its own bucket (dense grid); when particles spread over
// an unbounded domain, cell coordinates are hashed into a table of about 2N
// buckets, so memory stays O(N) however far a particle flies. Either way a
// neighbour query visits the buckets of the 27 cells around a point; hashed
// buckets may hold far-away particles, which the caller's distance test drops.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "aligned_vector.h"
#include "lane.h"

namespace dem {

class CellGrid {
 public:
  // Layers of cells either side of the middle plane across the longest axis
  // numbered layer by layer. Why: two threads split the particles near the
  // middle, and their cut then falls between two layers, which the pair lists
  // cross as a plane. On the Morton curve alone the cut is a staircase, and the
  // particles of one thread that the other reads (the race's 15k: 970) lie
  // spread over most of its range (36 of 57 chunks); with the zone half as many
  // lie in a few chunks (474 in 10). On a Zen 5 the race's step on 2 threads
  // ran 6-8 % faster while its cores were far apart (the apparatus level to
  // 4 %), level to 6 % faster while near, and within 1 % on 1 thread
  // (docs/performance.md, "Layers at the threads' cut").
  // Four layers a side keep the cut in the zone where the balance of the
  // threads' work moves it off the middle; one was not enough.
  static constexpr std::int64_t kLayeredCells = 4;

  // Bins n particles with cells of edge cell_size (>= the largest interaction
  // distance). Afterwards sortedOrder() lists particle indices bucket by bucket.
  // With `layers_everywhere`, every layer of cells across the longest axis
  // is numbered in turn, each along a 2D Morton curve, not only the zone.
  void build(Lane<const double> x, Lane<const double> y, Lane<const double> z, std::size_t n, double cell_size,
             bool layers_everywhere = false);

  // The particles in bucket order: a permutation new_to_old for ParticleStore::permute.
  std::span<const std::int32_t> sortedOrder() const { return sorted_; }

  // Declares that the particles have been permuted into sortedOrder(), so
  // particle k is now the k-th entry: bucket b holds indices [start(b), start(b+1)).
  void adoptSortedOrder();
  // How many particles follow one whose bucket comes later (0: the particles
  // are in bucket order), in the order they were binned in.
  std::size_t orderBreaks() const;

  std::int32_t bucketStart(std::uint32_t b) const { return bucket_start_[b]; }
  std::int32_t bucketEnd(std::uint32_t b) const { return bucket_start_[b + 1]; }
  std::int32_t particleAt(std::int32_t slot) const { return sorted_[static_cast<std::size_t>(slot)]; }

  // The distinct buckets of the 27 cells around point p, in increasing order.
  // Returns how many were written into out.
  int neighbourBuckets(double px, double py, double pz, std::array<std::uint32_t, 27>& out) const;

  bool hashed() const { return hashed_; }
  std::size_t bucketCount() const { return bucket_start_.size() - 1; }
  double cellSize() const { return cell_size_; }

 private:
  std::array<std::int64_t, 3> cellOf(double px, double py, double pz) const;
  std::uint32_t bucketOf(std::int64_t ix, std::int64_t iy, std::int64_t iz) const;

  double cell_size_ = 1.0;
  double inv_cell_ = 1.0;
  std::array<double, 3> lo_{};
  std::array<std::int64_t, 3> dims_{};
  std::array<std::int64_t, 3> numbered_dims_{};  // the dims cell_rank_ was numbered for
  bool layers_everywhere_ = false, numbered_layers_everywhere_ = false;
  bool hashed_ = false;
  std::uint64_t hash_mask_ = 0;
  // The dense grid's numbering: the Morton curve through the cells below the
  // layered zone, the zone's layers in turn (each along a 2D Morton curve),
  // the curve through the cells above it.
  void numberCells();

  AlignedVector<std::uint32_t> cell_rank_;  // dense grid: bucket of each row-major cell
  AlignedVector<std::uint32_t> bucket_of_particle_;
  AlignedVector<std::int32_t> bucket_start_;  // bucketCount() + 1 entries
  AlignedVector<std::int32_t> sorted_;
};

}  // namespace dem
