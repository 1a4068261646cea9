// The `dem` command line: one subcommand a file (cli_*.cpp), registered here.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "cli_bench.h"
#include "cli_run.h"
#include "cli_sweep.h"
#include "stop_request.h"

int main(int argc, char** argv) {
  CLI::App app{"dem: discrete element solver"};
  app.require_subcommand(1);
  dem::addBenchCommand(app);
  dem::addRunCommands(app);
  dem::addSweepCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" that succeed; every real one is one line.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "dem: error: " << e.what() << '\n';
    return 2;
  } catch (const dem::RunStopped& e) {
    std::cerr << "dem: " << e.what() << '\n';
    return 130;  // the shell's code for a run ended by a signal it was sent
  } catch (const std::exception& e) {
    std::cerr << "dem: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
