// `dem sweep`: a parameter study from a sweep file (sweep_file.h), run here
// point after point, listed as `dem run` commands for GNU parallel or a batch
// array, or collected into its summary table.
#pragma once

#include <CLI/CLI.hpp>

namespace dem {

void addSweepCommand(CLI::App& app);

}  // namespace dem
