#include "cli_bench.h"

#include <omp.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include "bench_run.h"
#include "cli_options.h"

namespace dem {
namespace {

struct BenchOptions {
  std::string packing;
  std::uint64_t steps = 5000;
  int threads = 0;  // 0: not given, use OpenMP's default
  std::string json;
};

// The JSON result is written under a temporary name and renamed when whole,
// so a crash never leaves a file that looks complete; its folder is made and
// tried before the run, so an unwritable path fails at once, not after it.
void runBenchCommand(const BenchOptions& o) {
  const std::filesystem::path json(o.json);
  const std::filesystem::path partial = o.json + ".partial";
  if (!o.json.empty()) {
    std::error_code ec;
    if (json.has_parent_path()) std::filesystem::create_directories(json.parent_path(), ec);
    std::ofstream probe(partial);
    if (!probe) throw std::runtime_error(o.json + ": cannot write the JSON result there (folder not writable?)");
  }
  const int threads = o.threads == 0 ? omp_get_max_threads() : o.threads;
  const BenchResult r = runBench(o.packing, o.steps, threads);
  std::cout << formatBenchResult(r) << std::flush;
  if (!o.json.empty()) {
    {
      std::ofstream out(partial);
      out << toJson(r).dump(2) << '\n';
      if (!out) throw std::runtime_error(o.json + ": writing the JSON result failed");
    }
    std::filesystem::rename(partial, json);
  }
}

}  // namespace

void addBenchCommand(CLI::App& app) {
  auto opts = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand("bench", "Time the peer-race benchmark on a packing (see bench/README)");
  cmd->add_option("--packing", opts->packing, "packing file: `x y z r` in m, `# box:` header")->required();
  cmd->add_option("--steps", opts->steps, "timed steps")->capture_default_str();
  cmd->add_option("--threads", opts->threads, "OpenMP threads (default: OpenMP's default)")
      ->check(threadCountValidator());
  cmd->add_option("--json", opts->json, "also write the numbers to this JSON file");
  cmd->callback([opts] { runBenchCommand(*opts); });
}

}  // namespace dem
