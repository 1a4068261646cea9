// Command-line checks every `dem` subcommand shares.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace dem {

// --threads: a whole number of at least 1, with one clear message otherwise.
inline CLI::Validator threadCountValidator() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        try {
          std::size_t used = 0;
          const int n = std::stoi(value, &used);
          if (used == value.size() && n >= 1) return "";
        } catch (const std::exception&) {
        }
        return "must be a whole number >= 1, got '" + value + "'";
      },
      "INT >= 1");
}

}  // namespace dem
