// Every key a case file may hold: its type, unit, default, the tests it
// applies to, the values allowed, and what it means. The parser validates
// against this table, `dem check` prints cases with it, and cases/README.md
// is generated from it (`dem keys --markdown`), so the three cannot disagree.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "units.h"

namespace dem {

enum class KeyKind {
  Quantity,      // a number with a unit (plain number when dimensionless)
  Integer,       // a whole number
  Boolean,       // true or false
  Text,          // a free string
  Choice,        // one of a fixed set of words
  QuantityList,  // an array of quantities
};

// Bit mask of the lab tests a key belongs to.
enum TestMask : unsigned {
  kTriaxial = 1u,
  kStaticSimpleShear = 2u,
  kCyclicSimpleShear = 4u,
  kSimpleShear = kStaticSimpleShear | kCyclicSimpleShear,
  kAllTests = kTriaxial | kSimpleShear,
};

struct KeySpec {
  std::string_view path;  // "section.key"
  KeyKind kind = KeyKind::Quantity;
  Dimension dimension = Dimension::Dimensionless;
  // Default as a user would write it; empty: required.
  std::string_view default_text;
  unsigned tests = kAllTests;
  // Allowed range, in SI (checked for quantities and integers).
  double min = -1e300, max = 1e300;
  bool min_exclusive = false;
  bool allow_auto = false;   // the word "auto" is accepted (the solver chooses)
  std::string_view choices;  // Choice: words separated by '|'
  std::string_view meaning;
};

std::span<const KeySpec> caseKeys();

// Keys that cannot change what a finished run holds, only whether or how
// often it stops or reports (step limits, checkpoint and log intervals): a
// run may be resumed with other values of them.
bool isBookkeepingKey(std::string_view path);
// Keys that act only from the start of shear (loading but the locked fraction, the test's own
// section, the shear snapshots, the quasi-static bound) or only name the run:
// two cases that differ in nothing else prepare the same specimen.
bool isShearOnlyKey(std::string_view path);
const KeySpec* findKey(std::string_view path);

// The value of lab test names as written in case.test.
unsigned testMaskOf(std::string_view test_name);

// cases/README.md's key reference, as Markdown.
std::string keysMarkdown();

}  // namespace dem
