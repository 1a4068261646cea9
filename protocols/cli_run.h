// `dem run`, `dem check` and `dem keys`: one case from the command line.
#pragma once

#include <CLI/CLI.hpp>

namespace dem {

void addRunCommands(CLI::App& app);

}  // namespace dem
