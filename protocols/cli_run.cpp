#include "cli_run.h"

#include <iostream>
#include <memory>
#include <sstream>

#include "case_run.h"
#include "case_setup.h"
#include "cli_options.h"
#include "progress.h"
#include "stop_request.h"

namespace dem {

namespace {

struct RunArgs {
  std::string case_file;
  std::string out;
  int threads = 0;
  bool resume = false;
  bool force = false;
  std::string specimens;
  std::vector<std::string> set;
};

void printEstimate(const Case& c) {
  const CaseEstimate e = estimateCase(c);
  std::cout << "\n# Estimates before the run (from the case alone):\n"
            << "#   particles at generation    ~" << static_cast<long long>(e.particles) << "\n"
            << "#   mass scale                 " << e.mass_scale << "\n"
            << "#   critical step (scaled)     " << formatQuantity(e.critical_step, Dimension::Time)
            << " (smallest sphere, 10 contacts)\n"
            << "#   shear time step            " << formatQuantity(e.shear_time_step, Dimension::Time)
            << ", mass scale " << e.shear_mass_scale << "\n"
            << "#   shear inertial number      " << e.inertial_number << " (bound "
            << c.number("numerics.max_inertial_number") << ")\n"
            << "#   shear steps                ~" << static_cast<long long>(e.shear_steps) << "\n";
}

// A fixed step far above the critical one is otherwise refused only once the
// specimen has grown, minutes into a large run. The estimate (smallest sphere,
// normal contacts only) errs long: the shear stiffness and rotation it leaves
// out shorten the real step (cdss_quick: about 0.8 of it). Refusing only
// beyond twice the estimate keeps clear of steps the run would take; the
// exact check still follows generation.
void refuseImpossibleTimeStep(const Case& c, const std::string& file) {
  if (c.isAuto("numerics.time_step") || c.isAuto("numerics.mass_scale")) return;
  if (c.text("material.size_distribution") == "grading") return;  // the estimate knows radius_min only
  constexpr double kMargin = 2.0;
  const CaseEstimate e = estimateCase(c);
  const double dt = c.number("numerics.time_step");
  if (!(dt > kMargin * e.critical_step)) return;
  const double scale = c.number("numerics.mass_scale") * (dt / e.critical_step) * (dt / e.critical_step);
  std::ostringstream m;
  m.precision(3);
  m << file << ": numerics.time_step = " << formatQuantity(dt, Dimension::Time)
    << " is far above the critical step of this case, about " << e.critical_step
    << " s with numerics.mass_scale = " << c.number("numerics.mass_scale")
    << " (estimated for the smallest sphere); lower numerics.time_step, raise "
    << "numerics.mass_scale to about " << scale << ", or set numerics.mass_scale = \"auto\"";
  throw CaseError(m.str());
}

// Without --out a run goes to out/<case.name>: only a name that is one plain
// folder name may choose it.
std::filesystem::path defaultOutFolder(const Case& c) {
  const std::string& name = c.name();
  const bool plain = !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
                     name.find('\\') == std::string::npos;
  if (!plain)
    throw CaseError("case.name \"" + name +
                    "\" cannot name the default output folder out/<case.name> (it must be one folder name: not "
                    "empty, '.' or '..', no '/' or '\\'); give --out DIR");
  return std::filesystem::path("out") / name;
}

}  // namespace

void addRunCommands(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "run one case to its results file (DIR/result.h5)");
  run->add_option("case", args->case_file, "case file (TOML; see cases/README.md)")->required();
  run->add_option("--out", args->out, "output folder (default: out/<case name>)");
  run->add_option("--threads", args->threads, "OpenMP threads (default: OpenMP's default)")
      ->check(threadCountValidator());
  run->add_flag("--resume", args->resume, "continue from the folder's last checkpoint (or report it finished)");
  run->add_flag("--force", args->force, "discard what the folder holds and start over");
  run->add_option("--set", args->set, "override a key: --set material.friction=0.5 (repeatable)");
  run->add_option("--specimens", args->specimens,
                  "share prepared specimens through folder DIR: start the shear from the one stored there for "
                  "this case's preparation (everything before shear), or store this run's");
  run->callback([args] {
    installStopHandlers();
    const Case c = Case::fromFile(args->case_file, args->set);
    refuseImpossibleTimeStep(c, args->case_file);
    RunOptions o;
    o.out_dir = args->out.empty() ? defaultOutFolder(c) : std::filesystem::path(args->out);
    o.threads = args->threads;
    o.resume = args->resume;
    o.force = args->force;
    o.specimen_store = args->specimens;
    o.log = &std::cerr;
    o.interactive = isTerminal(std::cerr);
    const RunOutcome r = runCase(c, o);
    if (r.already_finished) std::cerr << "dem: " << r.result.string() << " is already finished\n";
    std::cout << r.result.string() << '\n';
  });

  auto check_args = std::make_shared<RunArgs>();
  CLI::App* check = app.add_subcommand("check", "validate a case without running it and print it resolved");
  check->add_option("case", check_args->case_file, "case file (TOML)")->required();
  check->add_option("--set", check_args->set, "override a key: --set material.friction=0.5 (repeatable)");
  check->callback([check_args] {
    const Case c = Case::fromFile(check_args->case_file, check_args->set);
    refuseImpossibleTimeStep(c, check_args->case_file);
    std::cout << c.resolvedToml();
    printEstimate(c);
    if (estimateCase(c).inertial_number > c.number("numerics.max_inertial_number"))
      std::cout << "# warning: the estimated inertial number is above the bound; the run will refuse the shear "
                   "if the generated specimen confirms it\n";
  });

  auto markdown = std::make_shared<bool>(false);
  CLI::App* keys = app.add_subcommand("keys", "list every case key with unit, default and meaning");
  keys->add_flag("--markdown", *markdown, "as the Markdown table of cases/README.md");
  // The callback holds the flag's storage, so it lives as long as the command.
  keys->callback([markdown] { std::cout << keysMarkdown(); });
}

}  // namespace dem
