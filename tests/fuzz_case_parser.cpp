// libFuzzer target of the case parser (scripts/fuzz-case-parser). Any bytes
// may be refused with a CaseError or UnitError; anything else thrown, a crash,
// or an accepted case whose resolved form does not read back to itself is a
// bug. Lines starting "#set " (TOML comments) are also passed as --set values,
// so overrides get fuzzed too.
//
// Built with DEM_FUZZ_MAIN (under g++, by the normal build) it reads files and
// folders named on the command line instead: the seed corpus as a ctest.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "case_file.h"

namespace {

[[noreturn]] void bug(const std::string& what, std::string_view input) {
  std::fprintf(stderr, "fuzz_case_parser: %s\n--- input ---\n%.*s\n---\n", what.c_str(), static_cast<int>(input.size()),
               input.data());
  std::abort();
}

std::vector<std::string> overridesIn(std::string_view text) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(begin, end - begin);
    if (line.substr(0, 5) == "#set ") out.emplace_back(line.substr(5));
    begin = end + 1;
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::optional<dem::Case> c;
  try {
    c = dem::Case::fromText(text, "fuzz.toml", overridesIn(text));
  } catch (const dem::CaseError&) {
    return 0;
  } catch (const dem::UnitError&) {
    return 0;
  } catch (const std::exception& e) {
    bug(std::string("unexpected exception: ") + e.what(), text);
  }
  // An accepted case: its resolved form must read back to the same text.
  std::string resolved, again;
  try {
    resolved = c->resolvedToml();
    again = dem::Case::fromText(resolved, "resolved.toml").resolvedToml();
  } catch (const std::exception& e) {
    bug(std::string("the resolved case does not read back: ") + e.what() + "\n--- resolved ---\n" + resolved, text);
  }
  if (again != resolved)
    bug("the resolved case changes on reading back:\n" + resolved + "--- read back ---\n" + again, text);
  return 0;
}

#ifdef DEM_FUZZ_MAIN
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

// Runs every file given (folders: every file inside, recursively).
int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const fs::path p(argv[i]);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::is_regular_file(p)) {
      files.push_back(p);
    } else {
      std::cerr << "fuzz_case_parser: no file or folder " << p << '\n';
      return 2;
    }
  }
  if (files.empty()) {
    std::cerr << "fuzz_case_parser: no inputs given\n";
    return 2;
  }
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    const std::string s = bytes.str();
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  }
  std::cout << "fuzz_case_parser: " << files.size() << " inputs, no failures\n";
  return 0;
}
#endif
