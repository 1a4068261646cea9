// The results file of `dem run`: one HDF5 file with the run's metadata, its
// measured series, its summary numbers and particle snapshots, plus an XDMF
// side file so ParaView opens the snapshots. scripts/read_result.py reads it
// from Python.
//
// Layout (format "dem-result", format_version 1):
//   /                      attributes: format = "dem-result", format_version = 1 (int32),
//                          every metadata attribute as a string, in the order given,
//                          and complete = 1 (int32), written last just before closing:
//                          readers refuse a file without it (a killed or failed writer)
//   /case                  string dataset, the resolved case text (TOML)
//   /series/<table>/<col>  1-D float64 [rows], chunked 4096, extendible, shuffle + deflate 4,
//                          attribute unit (string, "-" for dimensionless); tables and
//                          columns keep their order (creation order is tracked)
//   /summary/<name>        scalar float64, attribute unit
//   /snapshots/00000 ...   one group per snapshot, in order, five-digit index;
//                          attributes step (uint64), time (float64), time_unit = "s", phase (string);
//                          datasets, chunked + shuffle + deflate, each with attribute unit:
//                            position [n,3] m, velocity [n,3] m/s, angular_velocity [n,3] rad/s,
//                            radius [n] m, id [n] int64 "-",
//                            contact_pairs [m,2] int32 "-" (indices into this snapshot's arrays),
//                            contact_force [m,3] N (force on the first particle of the pair)
//                          n = 0 and m = 0 are legal (empty datasets).
// All strings are variable-length UTF-8. The snapshot file written during a run
// (writeSnapshotFile) has format "dem-snapshot", the same root attributes and
// one group /snapshot laid out as a /snapshots/<k> group above.
//
// Side file <result>.xmf (XDMF 3): a temporal collection with, per snapshot, a
// spatial collection of the grids "particles" (Polyvertex; geometry position;
// radius, velocity, angular_velocity, id) and "contacts" (Polyline of 2 nodes from
// contact_pairs over the same positions; cell attribute force). It names the
// .h5 by its file name, so the two must stay side by side. Empty parts are left
// out, as ParaView's XDMF reader fails on empty items: a snapshot without
// particles has no grids, one without contacts no connectivity and no force.
//
// HDF5 is not used from several threads at once here: call from one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace dem {

struct Column {
  std::string name;
  std::string unit;  // "-" for dimensionless
  std::vector<double> values;
};

struct Table {
  std::string name;
  std::vector<Column> columns;  // equal-length columns
};

struct Scalar {
  std::string name;
  std::string unit;
  double value = 0.0;
};

// One instant of the particles.
struct ParticleSnapshot {
  std::uint64_t step = 0;
  double time = 0.0;  // s
  std::string phase;
  std::vector<double> position, velocity, angular_velocity;  // n*3, row-major xyz, m, m/s, rad/s
  std::vector<double> radius;                                // n, m
  std::vector<std::int64_t> id;                              // n
  std::vector<std::int32_t> contact_pairs;                   // m*2, indices into this snapshot's arrays
  std::vector<double> contact_force;                         // m*3, N, force on the first of the pair
};

struct ResultMetadata {
  // Root string attributes; the names format, format_version and complete are reserved.
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string case_text;  // the resolved case (TOML)
};

// Writes one snapshot into its own small HDF5 file, under path + ".partial"
// renamed when whole, so a kill during a run loses at most the snapshot being
// written. Throws std::runtime_error naming the path (inconsistent sizes, a
// missing or unwritable folder, HDF5 failure); nothing is left at path then.
void writeSnapshotFile(const std::filesystem::path& path, const ParticleSnapshot& s);
ParticleSnapshot readSnapshotFile(const std::filesystem::path& path);

// Writes the whole result: path + ".partial" first, renamed to path when whole,
// then the XDMF side file (path with extension .xmf, also via a temporary name).
// snapshot_files (from writeSnapshotFile) are copied in, in order, and are left
// in place. On failure throws std::runtime_error naming the path and leaves
// neither path.partial nor a new file at path (an older file at path is kept);
// a failure on the .xmf alone leaves the complete .h5 and says so.
void writeResultFile(const std::filesystem::path& path, const ResultMetadata& meta, const std::vector<Table>& tables,
                     const std::vector<Scalar>& summary, const std::vector<std::filesystem::path>& snapshot_files);

struct ResultFile {
  ResultMetadata meta;
  std::vector<Table> tables;
  std::vector<Scalar> summary;
  std::size_t snapshot_count = 0;
  bool complete = false;  // true whenever readResultFile returns: it refuses incomplete files
};

// Reading back, for tests, sweeps and users. Both throw std::runtime_error with
// a clear message if path is not a complete dem result.
ResultFile readResultFile(const std::filesystem::path& path);
ParticleSnapshot readSnapshot(const std::filesystem::path& result, std::size_t k);

// True for a readable dem result whose writer finished; never throws.
bool isCompleteResult(const std::filesystem::path& path) noexcept;

}  // namespace dem
