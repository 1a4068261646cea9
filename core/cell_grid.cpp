#include "cell_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace dem {

namespace {
// Largest dense grid, in cells per particle, before we switch to hashing.
constexpr std::int64_t kDenseCellsPerParticle = 8;
constexpr std::int64_t kMinDenseCells = 1 << 12;
}  // namespace

std::array<std::int64_t, 3> CellGrid::cellOf(double px, double py, double pz) const {
  return {static_cast<std::int64_t>(std::floor((px - lo_[0]) * inv_cell_)),
          static_cast<std::int64_t>(std::floor((py - lo_[1]) * inv_cell_)),
          static_cast<std::int64_t>(std::floor((pz - lo_[2]) * inv_cell_))};
}

namespace {
// Spreads the low 21 bits of v three apart (bit k goes to bit 3k).
std::uint64_t spreadBits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// Spreads the low 21 bits of v two apart (bit k goes to bit 2k).
std::uint64_t spreadBits2(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 16) & 0x0000ffff0000ffffull;
  v = (v | v << 8) & 0x00ff00ff00ff00ffull;
  v = (v | v << 4) & 0x0f0f0f0f0f0f0f0full;
  v = (v | v << 2) & 0x3333333333333333ull;
  v = (v | v << 1) & 0x5555555555555555ull;
  return v;
}

// A cell's place in the numbering: its group (0: the Morton curve below the
// layered zone, 1: the zone, 2: the curve above it), then its key within the group.
struct CellOrder {
  int group;
  std::uint64_t key;
  std::uint32_t cell;  // row-major index
  bool operator<(const CellOrder& o) const { return group != o.group ? group < o.group : key < o.key; }
};

}  // namespace

void CellGrid::numberCells() {
  const std::size_t cells = static_cast<std::size_t>(dims_[0] * dims_[1] * dims_[2]);
  if (cell_rank_.size() == cells && numbered_dims_ == dims_ && numbered_layers_everywhere_ == layers_everywhere_)
    return;  // same grid as last time
  // The zone lies across the longest axis (the first of equals).
  int axis = 0;
  for (int c = 1; c < 3; ++c)
    if (dims_[c] > dims_[axis]) axis = c;
  const int across[2] = {(axis + 1) % 3, (axis + 2) % 3};
  const std::int64_t middle = dims_[axis] / 2;
  std::vector<CellOrder> order(cells);
  for (std::int64_t iz = 0, c = 0; iz < dims_[2]; ++iz)
    for (std::int64_t iy = 0; iy < dims_[1]; ++iy)
      for (std::int64_t ix = 0; ix < dims_[0]; ++ix, ++c) {
        const std::uint64_t q[3] = {static_cast<std::uint64_t>(ix), static_cast<std::uint64_t>(iy),
                                    static_cast<std::uint64_t>(iz)};
        const std::int64_t layer = static_cast<std::int64_t>(q[axis]) - middle;  // the zone: [-k, k)
        CellOrder& o = order[static_cast<std::size_t>(c)];
        o.cell = static_cast<std::uint32_t>(c);
        if (!layers_everywhere_ && (layer < -kLayeredCells || layer >= kLayeredCells)) {
          o.group = layer < 0 ? 0 : 2;
          o.key = spreadBits(q[0]) | spreadBits(q[1]) << 1 | spreadBits(q[2]) << 2;
        } else {
          // Layer by layer; within a layer along the 2D Morton curve (21 bits a coordinate).
          o.group = 1;
          o.key = q[axis] << 42 | spreadBits2(q[across[0]]) | spreadBits2(q[across[1]]) << 1;
        }
      }
  std::sort(order.begin(), order.end());
  cell_rank_.resize(cells);
  for (std::size_t rank = 0; rank < cells; ++rank) cell_rank_[order[rank].cell] = static_cast<std::uint32_t>(rank);
  numbered_dims_ = dims_;
  numbered_layers_everywhere_ = layers_everywhere_;
}

std::uint32_t CellGrid::bucketOf(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
  if (!hashed_) return cell_rank_[static_cast<std::size_t>(ix + dims_[0] * (iy + dims_[1] * iz))];
  // Teschner et al. (2003) spatial hash of the integer cell coordinates.
  const std::uint64_t h = (static_cast<std::uint64_t>(ix) * 73856093ull) ^
                          (static_cast<std::uint64_t>(iy) * 19349663ull) ^
                          (static_cast<std::uint64_t>(iz) * 83492791ull);
  return static_cast<std::uint32_t>(h & hash_mask_);
}

void CellGrid::build(Lane<const double> x, Lane<const double> y, Lane<const double> z, std::size_t n, double cell_size,
                     bool layers_everywhere) {
  if (!(cell_size > 0.0)) throw std::invalid_argument("cell size must be positive");
  cell_size_ = cell_size;
  layers_everywhere_ = layers_everywhere;
  inv_cell_ = 1.0 / cell_size;

  std::array<double, 3> hi{};
  lo_ = {0.0, 0.0, 0.0};
  if (n > 0) {
    lo_ = {x[0], y[0], z[0]};
    hi = lo_;
  }
  const Lane<const double> coords[3] = {x, y, z};
  for (int c = 0; c < 3; ++c) {
    double lo_c = lo_[c], hi_c = hi[c];
#pragma omp parallel for reduction(min : lo_c) reduction(max : hi_c)
    for (std::size_t i = 0; i < n; ++i) {
      lo_c = std::min(lo_c, coords[c][i]);
      hi_c = std::max(hi_c, coords[c][i]);
    }
    if (!std::isfinite(lo_c) || !std::isfinite(hi_c))
      throw std::runtime_error("cell grid: a particle position is not finite");
    lo_[c] = lo_c;
    hi[c] = hi_c;
  }

  // Dense if the bounding box holds a modest number of cells, hashed otherwise.
  double cells = 1.0;
  for (int c = 0; c < 3; ++c) {
    const double extent = std::floor((hi[c] - lo_[c]) * inv_cell_) + 1.0;
    dims_[c] = static_cast<std::int64_t>(std::min(extent, 1e15));
    cells *= extent;
  }
  const double dense_limit = static_cast<double>(
      std::max<std::int64_t>(kMinDenseCells, kDenseCellsPerParticle * static_cast<std::int64_t>(n)));
  hashed_ = cells > dense_limit;
  std::size_t buckets = static_cast<std::size_t>(cells);
  if (hashed_) {
    buckets = 1;
    while (buckets < 2 * std::max<std::size_t>(n, 1)) buckets <<= 1;
    hash_mask_ = buckets - 1;
  } else {
    numberCells();
  }

  // Count, scan, scatter. The scatter walks particles in index order, so the
  // sort is stable and independent of the thread count.
  bucket_of_particle_.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const auto cell = cellOf(x[i], y[i], z[i]);
    bucket_of_particle_[i] = bucketOf(cell[0], cell[1], cell[2]);
  }
  bucket_start_.assign(buckets + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++bucket_start_[bucket_of_particle_[i] + 1];
  for (std::size_t b = 0; b < buckets; ++b) bucket_start_[b + 1] += bucket_start_[b];
  sorted_.resize(n);
  AlignedVector<std::int32_t> fill(bucket_start_.begin(), bucket_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    sorted_[static_cast<std::size_t>(fill[bucket_of_particle_[i]]++)] = static_cast<std::int32_t>(i);
}

void CellGrid::adoptSortedOrder() {
  for (std::size_t k = 0; k < sorted_.size(); ++k) sorted_[k] = static_cast<std::int32_t>(k);
}

std::size_t CellGrid::orderBreaks() const {
  std::size_t breaks = 0;
  for (std::size_t i = 1; i < bucket_of_particle_.size(); ++i)
    breaks += bucket_of_particle_[i] < bucket_of_particle_[i - 1];
  return breaks;
}

int CellGrid::neighbourBuckets(double px, double py, double pz, std::array<std::uint32_t, 27>& out) const {
  const auto c = cellOf(px, py, pz);
  int count = 0;
  for (std::int64_t dz = -1; dz <= 1; ++dz)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const std::int64_t ix = c[0] + dx, iy = c[1] + dy, iz = c[2] + dz;
        if (!hashed_ && (ix < 0 || iy < 0 || iz < 0 || ix >= dims_[0] || iy >= dims_[1] || iz >= dims_[2])) continue;
        out[static_cast<std::size_t>(count++)] = bucketOf(ix, iy, iz);
      }
  std::sort(out.begin(), out.begin() + count);
  return static_cast<int>(std::unique(out.begin(), out.begin() + count) - out.begin());
}

}  // namespace dem
