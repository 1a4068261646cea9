#include "cli_sweep.h"

#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "cli_options.h"
#include "progress.h"
#include "stop_request.h"
#include "sweep_run.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

struct SweepArgs {
  std::string sweep_file;
  std::string out;
  int threads = 0;
  int jobs = 1;
  bool list = false;
  bool summary_only = false;
};

constexpr char kFooter[] = R"(
A sweep file names a case, or several, and the overrides of each point (see protocols/sweep_file.h):
  [sweep]  name = "friction_study", case = "../quick/cdss_quick.toml" (relative to the sweep file)
           or, for several case files, cases = ["a.toml", "b.toml"] instead of case
  [grid]   "material.friction" = [0.3, 0.475]       every combination of the lists
  [list]   "case.seed" = [1, 2]                      zipped: point k takes value k of each
  [set]    "cyclic.max_cycles" = 3                   the same for every point (and every case file)
Each case file is crossed with the [grid] and [list] points (the case files varying slowest); with
cases = [...] both may be left out: one point per case file, e.g. a study's whole set of runs.
Every point is checked before anything runs. Point k runs in DIR/<k>_<swept values>/ (as `dem run`),
or DIR/<k>_<case name>_<swept values>/ for cases = [...]; running the sweep again skips finished
points and resumes killed ones from their checkpoints. At the end DIR/summary.csv and DIR/summary.h5
hold one row per point (its case for cases = [...], swept values, status, every summary number of
its result); the exit status is 1 if a point failed or is missing. Points that differ only in keys
acting from the start of shear (loading, [triaxial], [static_shear], [cyclic]) share one prepared
specimen through DIR/specimens/: the first to finish consolidation keeps it, the others start their
shear from it (the same bits they would have prepared themselves; order such points one after another
when running them in parallel yourself).

--jobs N runs N points at once, each a `dem run` process with its progress in its folder's
sweep_log.txt, on --threads threads each (default: the cores shared out, 1 each for --jobs 2 on 2
cores); every 5 minutes the sweep repeats each running point's latest progress line. Points that
share a specimen wait until the first of them has stored it. Ctrl-C or SIGTERM makes every running
point write its checkpoint and stop; run the same command again to continue.

Running the points elsewhere: --list prints one complete `dem run <the point's case file> ... --resume`
command per point, one per line, so
  dem sweep s.toml --list | parallel -j2                           (GNU parallel, 2 at a time)
  dem sweep s.toml --list | sed -n "${SLURM_ARRAY_TASK_ID}p" | sh  (a Slurm array, --array=1-<points>)
run them (again: finished points are skipped, killed ones resume), and then
  dem sweep s.toml --summary-only
writes the summary from the folders. Give --list and --summary-only the same --out.)";

// One word for a POSIX shell, whatever it holds (bare when nothing in it is special).
std::string shellQuote(const std::string& word) {
  constexpr std::string_view kPlain = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=.,/:@%";
  if (!word.empty() && word.find_first_not_of(kPlain) == std::string::npos) return word;
  std::string out = "'";
  for (const char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

fs::path thisBinary() {
  std::error_code ec;
  fs::path dem = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the dem binary's path (/proc/self/exe): " + ec.message());
  return dem;
}

void listCommands(const Sweep& sweep, const fs::path& out, int threads) {
  const fs::path root = fs::absolute(out).lexically_normal(), dem = thisBinary();
  for (const SweepPoint& p : sweep.points) {
    std::string line;
    for (const std::string& word : pointRunCommand(dem, root, p, threads)) {
      if (!line.empty()) line += ' ';
      line += shellQuote(word);
    }
    std::cout << line << '\n';
  }
}

}  // namespace

void addSweepCommand(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand("sweep", "run a parameter study: every point of a sweep file, then its summary");
  cmd->footer(kFooter);
  cmd->add_option("sweep", args->sweep_file, "sweep file (TOML)")->required();
  cmd->add_option("--out", args->out, "output folder (default: out/<sweep name>)");
  cmd->add_option("--threads", args->threads, "OpenMP threads per point (default: OpenMP's default)")
      ->check(threadCountValidator());
  CLI::Option* jobs =
      cmd->add_option("--jobs", args->jobs,
                      "points run at once, each a `dem run` of its own (default 1; with more, --threads defaults to "
                      "the cores shared out)")
          ->check(threadCountValidator());
  CLI::Option* list =
      cmd->add_flag("--list", args->list, "print one `dem run` shell command per point instead of running")
          ->excludes(jobs);
  cmd->add_flag("--summary-only", args->summary_only, "only write the summary from the point folders")
      ->excludes(list)
      ->excludes(jobs);
  cmd->callback([args] {
    const Sweep sweep = readSweepFile(args->sweep_file);
    const fs::path out = args->out.empty() ? fs::path("out") / sweep.name : fs::path(args->out);
    if (args->list) {
      listCommands(sweep, out, args->threads);
      return;
    }
    SweepReport report;
    if (args->summary_only) {
      report = collectSweep(sweep, out);
      std::cerr << "dem: sweep " << sweep.name << ": " << report.finished << " finished, " << report.failed
                << " failed, " << report.missing << " missing of " << sweep.points.size() << " points\n";
    } else {
      SweepOptions o;
      o.out_dir = out;
      o.threads = args->threads;
      o.jobs = args->jobs;
      if (o.jobs > 1) {
        o.dem_binary = thisBinary();
        o.exec_self = true;
      }
      o.log = &std::cerr;
      o.interactive = isTerminal(std::cerr);
      installStopHandlers();
      report = runSweep(sweep, o);
    }
    std::cout << report.csv.string() << '\n';
    if (report.failed + report.missing > 0)
      throw std::runtime_error(std::to_string(report.failed + report.missing) + " of " +
                               std::to_string(sweep.points.size()) + " points are not finished (" +
                               std::to_string(report.failed) + " failed, " + std::to_string(report.missing) +
                               " missing); see " + report.csv.string());
  });
}

}  // namespace dem
