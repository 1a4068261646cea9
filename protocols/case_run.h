// `dem run`: one case from generation to its results file, with progress,
// checkpoints every few minutes or steps, and resume after a kill that ends
// in the same bits as a run never interrupted.
//
// The output folder holds, while the run goes, work/checkpoint.bin (the whole
// state: case, runner, engine, driver) and work/snapshots/; at the end
// result.h5 and result.xmf appear (written under temporary names and renamed)
// and work/ is removed. A failed run leaves no result.h5. A folder holds one
// run at a time (.lock, folder_lock.h): a second one refuses.
#pragma once

#include <filesystem>
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

#include "case_file.h"

namespace dem {

// A run that cannot go on: the message says why and what to change.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  std::filesystem::path out_dir;
  int threads = 0;              // 0: OpenMP's default
  bool resume = false;          // continue from the folder's checkpoint if there is one
  bool force = false;           // discard whatever the folder holds and start over
  std::ostream* log = nullptr;  // progress and notes (nullptr: standard error)
  bool interactive = false;     // rewrite one progress line (a terminal)
  // Prepared specimens shared with runs of the same preparation
  // (specimen_store.h); empty: each run prepares its own.
  std::filesystem::path specimen_store;
};

struct RunOutcome {
  std::filesystem::path result;   // the complete results file
  bool already_finished = false;  // the folder held a complete result; nothing ran
};

RunOutcome runCase(const Case& c, const RunOptions& options);

// The file names inside a run folder.
std::filesystem::path resultPath(const std::filesystem::path& out_dir);
std::filesystem::path checkpointPath(const std::filesystem::path& out_dir);

}  // namespace dem
