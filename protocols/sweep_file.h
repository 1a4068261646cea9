// A sweep: one case file, or several, and the overrides that make each point
// of a parameter study, read from a small TOML file and checked completely
// (every point's case is built) before anything runs.
//
//   [sweep]
//   name = "friction_study"              # optional; default: the file's stem
//   case = "../quick/cdss_quick.toml"    # relative to the sweep file
//   [grid]                               # cartesian product of every list
//   "material.friction" = [0.3, 0.475]
//   [list]                               # zipped: point k takes element k of each list
//   "cyclic.strain_amplitude" = ["0.03 %", "0.1 %"]
//   "case.seed" = [1, 2]
//   [set]                                # the same override for every point
//   "cyclic.max_cycles" = 3
//
// [grid], [list] or both (the grid times the zipped list, the list varying
// fastest; within the grid the last key varies fastest). Keys are case keys
// (`dem keys`), quoted or as dotted TOML keys.
//
// Several case files, e.g. a study's whole set of runs:
//
//   [sweep]
//   name = "paper"
//   cases = ["triaxial_300kpa.toml", "sdss_25kpa.toml"]   # relative to the sweep file
//
// `cases` replaces `case` (give exactly one of the two; the list is not empty,
// and names each file once). Every case file is crossed with the [grid] and
// [list] points, the case files varying slowest, in the order given; [grid]
// and [list] may then both be left out (one point per case file). [set]
// applies to every case file. Point folders start with the index and the
// case file's own case.name (the name before any override):
// "003_cdss_loose_030", "003_cdss_loose_030_friction=0.3".
#pragma once

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "case_file.h"

namespace dem {

// One clear message about the sweep file: where (file:line), which key or
// point, what is wrong.
class SweepError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct SweepOverride {
  std::string key;      // "material.friction"
  std::string toml;     // the value as TOML, as Case reads it: 0.3, "0 %", [1, 2]
  std::string written;  // the value for tables and folder names: 0.3, 0 %
  std::string section;  // "grid", "list" or "set"
  long line = 0;        // in the sweep file
  std::string assignment() const { return key + "=" + toml; }
};

struct SweepPoint {
  std::size_t index = 0;
  std::string folder;                            // "000_friction=0.3_locked_fraction=0"
  std::filesystem::path case_file;               // the point's case file, absolute
  std::string case_name;                         // that file's case.name (its stem if it has none)
  std::vector<SweepOverride> overrides;          // [set] first, then [grid], then [list]
  std::vector<std::string> assignments() const;  // "key=value" for Case::fromFile and `dem run --set`
  const SweepOverride* find(const std::string& key) const;
  Case resolved;  // the point's case file with the overrides
};

struct Sweep {
  std::filesystem::path file;  // the sweep file as given
  std::string name;
  bool multi_case = false;                        // given as cases = [...] (even a list of one)
  std::vector<std::filesystem::path> case_files;  // absolute, in the sweep file's order; one for case = "..."
  std::vector<std::string> swept_keys;            // [grid] then [list], in file order
  std::vector<SweepPoint> points;
};

// Reads, expands and validates a sweep file. Throws SweepError (bad sweep
// file, or a point whose case is refused: the message names the sweep file's
// line, the point and the case's own reason).
Sweep readSweepFile(const std::filesystem::path& path);

}  // namespace dem
