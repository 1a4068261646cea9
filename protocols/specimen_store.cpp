#include "specimen_store.h"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "system_state.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPreparationFile = "preparation.toml";
constexpr const char* kStateFile = "state.bin";

fs::path snapshotName(std::size_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "snap_%05zu.h5", k);
  return name;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeAll(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write " + p.string());
}

}  // namespace

std::string preparationKey(const Case& c) {
  std::uint64_t h = 14695981039346656037ull;
  const std::string keyed = c.preparationToml() + "\nengine_state_version = " + std::to_string(systemStateVersion());
  for (const unsigned char ch : keyed) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

std::optional<StoredSpecimen> findStoredSpecimen(const fs::path& store, const Case& c) {
  const fs::path folder = store / preparationKey(c);
  std::error_code ec;
  if (!fs::is_regular_file(folder / kStateFile, ec)) return std::nullopt;
  // The key is a hash: the text decides.
  if (readAll(folder / kPreparationFile) != c.preparationToml()) return std::nullopt;
  StoredSpecimen s;
  s.folder = folder;
  s.state = readAll(folder / kStateFile);
  for (std::size_t k = 0; fs::is_regular_file(folder / snapshotName(k), ec); ++k)
    s.snapshots.push_back(folder / snapshotName(k));
  return s;
}

bool holdsSpecimen(const fs::path& store, const Case& c) {
  const fs::path folder = store / preparationKey(c);
  std::error_code ec;
  return fs::is_regular_file(folder / kStateFile, ec) && readAll(folder / kPreparationFile) == c.preparationToml();
}

fs::path storeSpecimen(const fs::path& store, const Case& c, const std::string& state,
                       const std::vector<fs::path>& snapshots) {
  const fs::path folder = store / preparationKey(c);
  std::error_code ec;
  if (fs::exists(folder / kStateFile, ec)) return folder;
  const fs::path tmp = store / (preparationKey(c) + ".tmp" + std::to_string(::getpid()));
  try {
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    writeAll(tmp / kPreparationFile, c.preparationToml());
    for (std::size_t k = 0; k < snapshots.size(); ++k) fs::copy_file(snapshots[k], tmp / snapshotName(k));
    writeAll(tmp / kStateFile, state);
    fs::rename(tmp, folder, ec);
    // A run that stored it first keeps its folder.
    if (ec && !fs::exists(folder / kStateFile))
      throw std::runtime_error("cannot rename " + tmp.string() + " to " + folder.string() + ": " + ec.message());
    fs::remove_all(tmp, ec);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp, ec);
    throw std::runtime_error(std::string("cannot store the specimen: ") + e.what());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  return folder;
}

}  // namespace dem
