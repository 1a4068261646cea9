// A case: a TOML file read against the key table (case_keys.h), with
// command-line overrides, checked completely before anything runs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "case_keys.h"

namespace dem {

// One clear message about the case: where (file:line), which key, what is
// wrong and what is allowed.
class CaseError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct CaseValue {
  const KeySpec* spec = nullptr;
  double number = 0.0;  // Quantity, in SI
  std::int64_t integer = 0;
  bool flag = false;
  std::string text;          // Text, Choice
  std::vector<double> list;  // QuantityList, in SI
  bool is_auto = false;
  std::string origin;  // "file.toml:12", "--set", or "default"
};

class Case {
 public:
  // Reads a case file; `overrides` are "key=value" (the value as TOML, or
  // bare text taken as a string). Throws CaseError.
  static Case fromFile(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});
  static Case fromText(std::string_view toml, std::string_view source_name,
                       const std::vector<std::string>& overrides = {});

  const std::string& name() const { return text("case.name"); }
  const std::string& testName() const { return text("case.test"); }
  unsigned test() const { return testMaskOf(testName()); }

  double number(std::string_view path) const;  // SI; throws if the key is "auto"
  bool isAuto(std::string_view path) const;
  std::int64_t integer(std::string_view path) const;
  bool flag(std::string_view path) const;
  const std::string& text(std::string_view path) const;
  const std::vector<double>& list(std::string_view path) const;

  // The whole case with every default filled in, as TOML with units: what
  // `dem check` prints and what a results file stores. Reading it back gives
  // the same case.
  std::string resolvedToml() const;
  // resolvedToml() without the bookkeeping keys: what makes two runs the same run.
  std::string identityToml() const;
  // identityToml() without the shear-only keys (isShearOnlyKey): what makes
  // two runs start their shear from the same specimen.
  std::string preparationToml() const;

 private:
  const CaseValue& at(std::string_view path) const;
  std::string toml(bool (*leave_out)(std::string_view path)) const;
  void applyDefaults();
  void checkConsistency() const;

  std::map<std::string, CaseValue, std::less<>> values_;
  std::string source_;
};

// Whether a resolved case stored earlier (in a checkpoint or a results file)
// is `current`. The stored text is read back against today's key table, so a
// key added since, at its default, does not make an old run a different case;
// neither does a bookkeeping key (isBookkeepingKey); a changed value of any
// other key, or a key that no longer exists, does.
bool isSameCase(std::string_view stored_resolved, const Case& current);

// A case's value re-read from text as a user would write it (for sweeps).
std::string formatCaseValue(const CaseValue& v);

}  // namespace dem
