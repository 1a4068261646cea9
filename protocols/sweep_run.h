// `dem sweep`: every point of a sweep run one after the other in this process
// (each through runCase with resume, so a finished point is skipped and a
// killed one continues from its checkpoint), or several at a time as `dem run`
// processes of their own (--jobs, sweep_jobs.h), then the summary table of the
// whole study. The same summary can be collected from the point folders alone,
// after the points were run elsewhere (`dem sweep --list | parallel`).
//
// <out>/<point folder>/    what `dem run --out <point folder>` leaves: result.h5, ...;
//                          sweep_error.txt when the point failed in a sweep (its message);
//                          sweep_log.txt, the run's progress, when it ran as a job
// <out>/summary.csv        one row per point, in point order. Columns:
//                            index, folder, case (only for cases = [...]: the case.name of the
//                            point's case file, as its folder starts), one per swept key (named
//                            by the key, the value as written in the sweep file), status (finished, failed or
//                            missing), message (why not finished; empty otherwise), then every
//                            summary scalar of the results, headed "name [unit]" (unit "-" for
//                            plain numbers), the union over points in first-seen order; an
//                            empty cell where a point has no such scalar. Numbers are written
//                            with the digits that read back to the same double (SI units).
// <out>/summary.h5         the same table:
//                            /           attributes format = "dem-sweep-summary", format_version = 1
//                                        (int32), sweep_name, sweep_file (strings), and case_file
//                                        (string) for case = "...", or case_files (1-D strings, in the
//                                        sweep file's order) for cases = [...]
//                            /points/<column>       1-D float64 [points], attribute unit: index,
//                                        status_code (0 finished, 1 failed, 2 missing), each swept key
//                                        whose value is a number (in SI; NaN for "auto"), every
//                                        summary scalar (NaN where a point has none)
//                            /points_text/<column>  1-D variable-length UTF-8 strings [points]:
//                                        folder, case and case_file (absolute path; both only for
//                                        cases = [...]), status, message, each swept key as written
//                          Both groups keep their columns in creation order.
// Both summary files are written under a temporary name and renamed.
#pragma once

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "results_file.h"
#include "sweep_file.h"

namespace dem {

struct SweepOptions {
  std::filesystem::path out_dir;
  int threads = 0;  // 0: OpenMP's default
  // Points run at once; more than 1: each a `dem run` process (threads 0
  // then shares the cores out among them).
  int jobs = 1;
  std::filesystem::path dem_binary;  // the `dem` the jobs run (needed for jobs > 1)
  // The jobs exec /proc/self/exe, this process's own image, even if the file
  // at dem_binary is rebuilt during an overnight sweep (dem sweep; a test's
  // process is not dem, so it runs dem_binary).
  bool exec_self = false;
  // How often the jobs' sweep repeats each running point's latest progress line, s.
  double status_interval_s = 300.0;
  std::ostream* log = nullptr;  // point lines and the runs' progress (nullptr: standard error)
  bool interactive = false;     // the runs rewrite one progress line (a terminal)
};

enum class PointStatus { Finished, Failed, Missing };
const char* pointStatusName(PointStatus s);

struct PointRecord {
  PointStatus status = PointStatus::Missing;
  std::string message;          // why not finished
  std::vector<Scalar> summary;  // of a finished point
};

struct SweepReport {
  std::vector<PointRecord> points;  // one per sweep point, in order
  std::size_t finished = 0, failed = 0, missing = 0;
  std::filesystem::path csv, h5;
};

// Runs every point not finished yet, then writes the summary. A point that
// throws is recorded as failed and the sweep goes on with the next one.
SweepReport runSweep(const Sweep& sweep, const SweepOptions& options);

// Only reads the point folders and writes the summary (--summary-only).
SweepReport collectSweep(const Sweep& sweep, const std::filesystem::path& out_dir);

// The folder of a point.
std::filesystem::path pointFolder(const std::filesystem::path& out_dir, const SweepPoint& p);
// "point 3/8 (002_friction=0.5)", as the sweep's log names a point.
std::string pointLabel(const Sweep& sweep, const SweepPoint& p);
// Where a point that failed in a sweep keeps its message.
std::filesystem::path sweepErrorPath(const std::filesystem::path& point_folder);
// What a point's folder holds (finished with its summary, failed and why, or
// missing), read without running anything.
PointRecord inspectPoint(const SweepPoint& p, const std::filesystem::path& folder);
// The words of the `dem run` command that runs a point into its folder under
// out_dir (absolute) and resumes it if it was killed: what --list prints and
// what a job runs. threads 0 leaves --threads out.
std::vector<std::string> pointRunCommand(const std::filesystem::path& dem_binary, const std::filesystem::path& out_dir,
                                         const SweepPoint& p, int threads);
// Where a sweep's points share their prepared specimens (specimen_store.h):
// points that differ only in what acts from the start of shear prepare one.
std::filesystem::path sweepSpecimenStore(const std::filesystem::path& out_dir);

}  // namespace dem
