// Prepared specimens shared between runs. Two cases that differ only in keys
// acting from the start of shear (Case::preparationToml: loading rate, cyclic
// amplitude, the test's own section, the run's name) generate and consolidate
// the same specimen, bit for bit. The first run to finish consolidation keeps
// its state in the store; the others start their shear from it, with the
// results they would have had preparing it themselves. A sweep shares its
// points' specimens through DIR/specimens.
//
// Layout: STORE/<key>/ holds preparation.toml (the text the key hashes),
// state.bin (the runner's checkpoint at the end of consolidation) and the
// preparation's snapshots snap_00000.h5, snap_00001.h5 ... A folder appears
// whole or not at all (written under a temporary name, then renamed).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "case_file.h"

namespace dem {

struct StoredSpecimen {
  std::filesystem::path folder;
  std::string state;                             // checkpoint bytes at the end of consolidation
  std::vector<std::filesystem::path> snapshots;  // the preparation's snapshots, in order
};

// 16 hex digits naming a case's preparation (FNV-1a of preparationToml() and
// the engine state version, so that a build whose checkpoints differ prepares
// anew instead of refusing the stored state).
std::string preparationKey(const Case& c);

// The stored specimen of this case's preparation, if the store holds one.
std::optional<StoredSpecimen> findStoredSpecimen(const std::filesystem::path& store, const Case& c);

// Whether the store holds this case's prepared specimen, without reading its
// state (what a sweep's jobs poll while one of them prepares it).
bool holdsSpecimen(const std::filesystem::path& store, const Case& c);

// Keeps a prepared specimen; returns its folder. Another run that stored the
// same preparation first wins (theirs are the same bits). Throws
// std::runtime_error if the store cannot be written.
std::filesystem::path storeSpecimen(const std::filesystem::path& store, const Case& c, const std::string& state,
                                    const std::vector<std::filesystem::path>& snapshots);

}  // namespace dem
