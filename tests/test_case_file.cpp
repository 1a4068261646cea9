// Case files: every class of bad input refused with one message that names
// the key, where it is (file:line) and what is allowed; defaults and --set;
// resolved cases that read back to themselves; and the `dem` command line's
// exit codes and messages for check, run and keys.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "case_file.h"
#include "specimen_store.h"

namespace fs = std::filesystem;
using namespace dem;

namespace {

// The smallest triaxial case; the line numbers below refer to it.
const std::string kTri = R"([case]
name = "t"
test = "triaxial"

[apparatus]
diameter = "10 mm"
height = "20 mm"

[specimen]
porosity = 0.4

[consolidation]
stress = "100 kPa"

[triaxial]
axial_strain_rate = "1 %/s"
)";
constexpr int kTriLines = 16;  // text appended to kTri starts on line 17

// `base` with `from` (which must occur once) replaced by `to`.
std::string replaced(const std::string& base, const std::string& from, const std::string& to) {
  const auto at = base.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  EXPECT_EQ(base.find(from, at + 1), std::string::npos) << from;
  std::string s = base;
  return s.replace(at, from.size(), to);
}

// The CaseError message reading `toml` throws ("" when it is accepted).
std::string caseErrorOf(const std::string& toml, const std::vector<std::string>& overrides = {}) {
  try {
    Case::fromText(toml, "t.toml", overrides);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

// The message holds every part (key, place, what is allowed), on one line.
void expectMessage(const std::string& message, std::initializer_list<std::string> parts) {
  ASSERT_FALSE(message.empty()) << "the case was accepted";
  for (const std::string& p : parts)
    EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

std::string line(int n) { return "t.toml:" + std::to_string(n) + ":"; }

}  // namespace

// ---- bad input, one class a test

TEST(CaseErrors, MalformedToml) {
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"", "stress = \"100 kPa")),
                {line(13), "not valid TOML"});
  expectMessage(caseErrorOf(replaced(kTri, "[apparatus]", "[apparatus")), {line(5), "not valid TOML"});
  expectMessage(caseErrorOf(kTri + "[specimen]\nporosity_rounds = 3\n"), {line(17), "not valid TOML"});
  expectMessage(caseErrorOf(replaced(kTri, "porosity = 0.4", "porosity = 0.4\nporosity = 0.5")),
                {line(11), "not valid TOML"});
}

TEST(CaseErrors, UnknownKeyInAKnownSection) {
  expectMessage(caseErrorOf(kTri + "\n[material]\nfrictoin = 0.5\n"),
                {line(kTriLines + 3), "material.frictoin", "unknown key", "friction", "radius_min"});
}

TEST(CaseErrors, UnknownSection) {
  expectMessage(caseErrorOf(kTri + "\n[materials]\nfriction = 0.5\n"),
                {line(kTriLines + 2), "[materials]", "unknown section", "material", "numerics", "cyclic"});
  expectMessage(caseErrorOf(kTri + "\n[material.extra]\nfriction = 0.5\n"), {"[material.extra]", "nested"});
}

TEST(CaseErrors, KeyOutsideASection) {
  expectMessage(caseErrorOf("friction = 0.5\n" + kTri), {line(1), "'friction'", "must sit in a section"});
}

TEST(CaseErrors, MissingUnitOnADimensionalQuantity) {
  expectMessage(caseErrorOf(replaced(kTri, "diameter = \"10 mm\"", "diameter = 10")),
                {line(6), "apparatus.diameter", "has no unit", "mm, m, cm, um"});
  // A quoted number without a unit is no better.
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"", "stress = \"100\"")),
                {line(13), "consolidation.stress", "has no unit", "kPa, Pa, MPa, GPa"});
}

TEST(CaseErrors, WrongUnit) {
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"", "stress = \"100 mm\"")),
                {line(13), "consolidation.stress", "is a length", "kPa, Pa, MPa, GPa"});
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"", "stress = \"100 bar\"")),
                {line(13), "consolidation.stress", "unknown unit 'bar'", "kPa, Pa, MPa, GPa"});
  expectMessage(caseErrorOf(kTri + "[material]\nfriction = \"0.5 mm\"\n"),
                {line(18), "material.friction", "no unit (a plain number)"});
}

TEST(CaseErrors, WrongType) {
  // A string where an integer is expected, and a fractional integer.
  expectMessage(caseErrorOf(kTri + "[output]\nsnapshot_every = \"1000\"\n"),
                {line(18), "output.snapshot_every", "a whole number"});
  expectMessage(caseErrorOf(kTri + "[output]\nsnapshot_every = 10.5\n"),
                {line(18), "output.snapshot_every", "a whole number"});
  expectMessage(caseErrorOf(kTri + "[output]\nsnapshot_contacts = \"yes\"\n"),
                {line(18), "output.snapshot_contacts", "true or false"});
  expectMessage(caseErrorOf(replaced(kTri, "name = \"t\"", "name = 5")), {line(2), "case.name", "a quoted text"});
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"", "stress = true")),
                {line(13), "consolidation.stress", "a quoted number with a unit", "kPa"});
  expectMessage(caseErrorOf(replaced(kTri, "porosity = 0.4", "porosity = 0.4\nporosity_control = 1")),
                {line(11), "specimen.porosity_control", "one of deletion, none"});
  expectMessage(caseErrorOf(kTri + "[material]\ngrading_diameters = \"0.2 mm\"\n"),
                {line(18), "material.grading_diameters", "an array of quantities", "mm"});
  expectMessage(caseErrorOf(kTri + "[material]\ngrading_diameters = [\"0.2 mm\", 0.4]\n"),
                {line(18), "material.grading_diameters", "has no unit", "mm"});
  expectMessage(caseErrorOf(replaced(kTri, "name = \"t\"", "name = \"\"")), {line(2), "case.name", "empty"});
}

TEST(CaseErrors, NegativeRadius) {
  expectMessage(caseErrorOf(kTri + "[material]\nradius_min = \"-0.1 mm\"\n"),
                {line(18), "material.radius_min", "out of range", "above 0 mm"});
  expectMessage(caseErrorOf(kTri + "[material]\nradius_min = \"0 mm\"\n"),
                {line(18), "material.radius_min", "above 0 mm"});
}

TEST(CaseErrors, RadiusMaxBelowRadiusMin) {
  expectMessage(caseErrorOf(kTri + "[material]\nradius_min = \"0.3 mm\"\nradius_max = \"0.2 mm\"\n"),
                {line(19), "material.radius_max", "\"0.2 mm\"", "at least material.radius_min", "\"0.3 mm\""});
  // From --set, the message says so.
  expectMessage(caseErrorOf(kTri, {"material.radius_max=0.1 mm"}),
                {"--set material.radius_max", "at least material.radius_min"});
}

TEST(CaseErrors, ImpossiblePorosity) {
  for (const char* bad : {"1.2", "0", "-0.3", "\"95 %\"", "\"0.4 mm\""}) {
    const std::string msg = caseErrorOf(replaced(kTri, "porosity = 0.4", std::string("porosity = ") + bad));
    expectMessage(msg, {line(10), "specimen.porosity"});
    if (std::string(bad) != "\"0.4 mm\"") expectMessage(msg, {"out of range", "between 20 % and 90 %"});
  }
}

TEST(CaseErrors, UnknownChoice) {
  expectMessage(
      caseErrorOf(kTri + "[material]\nsize_distribution = \"gaussian\"\n"),
      {line(18), "material.size_distribution", "\"gaussian\"", "uniform_by_number, uniform_by_volume, grading"});
  expectMessage(caseErrorOf(replaced(kTri, "test = \"triaxial\"", "test = \"oedometer\"")),
                {line(3), "case.test", "triaxial, static_simple_shear, cyclic_simple_shear"});
}

TEST(CaseErrors, KeyThatDoesNotApplyToTheTest) {
  expectMessage(caseErrorOf(kTri + "\n[cyclic]\nfrequency = \"2 Hz\"\n"),
                {line(kTriLines + 3), "cyclic.frequency", "does not apply to a triaxial test", "cyclic_simple_shear"});
  expectMessage(caseErrorOf(replaced(kTri, "height = \"20 mm\"", "height = \"20 mm\"\nrings = 4")),
                {line(8), "apparatus.rings", "does not apply", "static_simple_shear, cyclic_simple_shear"});
  expectMessage(caseErrorOf(kTri, {"static_shear.final_strain=20 %"}),
                {"--set static_shear.final_strain", "does not apply to a triaxial test"});
}

TEST(CaseErrors, MissingRequiredKey) {
  // No line holds a missing key: the message names the file.
  expectMessage(caseErrorOf(replaced(kTri, "stress = \"100 kPa\"\n", "")),
                {"t.toml: consolidation.stress is required for a triaxial test", "kPa, Pa, MPa, GPa"});
  expectMessage(caseErrorOf(replaced(kTri, "axial_strain_rate = \"1 %/s\"\n", "")),
                {"t.toml: triaxial.axial_strain_rate is required", "1/s, %/s"});
  expectMessage(caseErrorOf(replaced(kTri, "test = \"triaxial\"\n", "")),
                {"t.toml: case.test is required", "triaxial, static_simple_shear, cyclic_simple_shear"});
  expectMessage(caseErrorOf(replaced(kTri, "porosity = 0.4\n", "")), {"t.toml: specimen.porosity is required"});
}

TEST(CaseErrors, BadSet) {
  expectMessage(caseErrorOf(kTri, {"material.friction"}), {"--set material.friction", "key=value"});
  expectMessage(caseErrorOf(kTri, {"=0.5"}), {"--set =0.5", "key=value"});
  expectMessage(caseErrorOf(kTri, {"material.fricton=0.5"}), {"--set", "material.fricton", "unknown key"});
  expectMessage(caseErrorOf(kTri, {"material.friction=20"}),
                {"--set material.friction", "out of range", "between 0 and 10"});
  expectMessage(caseErrorOf(kTri, {"consolidation.stress=100"}), {"--set consolidation.stress", "has no unit", "kPa"});
  expectMessage(caseErrorOf(kTri, {"specimen.growth_stages=many"}), {"--set specimen.growth_stages", "a whole number"});
}

TEST(CaseErrors, InconsistentGradingAndApparatus) {
  const std::string grading = kTri + "[material]\nsize_distribution = \"grading\"\n";
  expectMessage(caseErrorOf(grading), {line(18), "material.grading_diameters", "same length, at least 2"});
  expectMessage(caseErrorOf(grading + "grading_diameters = [\"0.4 mm\", \"0.2 mm\"]\ngrading_passing = [0, 1]\n"),
                {line(19), "material.grading_diameters", "must increase"});
  expectMessage(caseErrorOf(grading + "grading_diameters = [\"0.2 mm\", \"0.4 mm\"]\ngrading_passing = [0, 0.9]\n"),
                {line(20), "material.grading_passing", "100 %"});
  // The largest particle of a grading is its last diameter, whatever radius_max says.
  expectMessage(caseErrorOf(grading + "grading_diameters = [\"0.2 mm\", \"4 mm\"]\ngrading_passing = [0, 1]\n"),
                {line(6), "apparatus.diameter", "3 of the largest particle diameters", "4 mm"});
  expectMessage(caseErrorOf(replaced(kTri, "diameter = \"10 mm\"", "diameter = \"1 mm\"")),
                {line(6), "apparatus.diameter", "0.5 mm"});
}

TEST(CaseErrors, ControlCharactersStayOnOneLine) {
  const std::string msg = caseErrorOf(replaced(kTri, "test = \"triaxial\"", "test = \"tri\\naxial\""));
  expectMessage(msg, {line(3), "case.test", "tri\\x0Aaxial"});
}

// toml++ 3.3 has undefined behaviour on these (marzer/tomlplusplus#295): they
// are refused before it reads them, while quoted text and comments keep any
// character.
TEST(CaseErrors, NonAsciiOutsideQuotes) {
  expectMessage(caseErrorOf(kTri + "[material]\nradius_min = 0.1 \xC2\xB5m\n"),
                {line(18), "not valid TOML", "non-ASCII character outside quotes", "\"0.1 \xC2\xB5m\""});
  expectMessage(caseErrorOf(replaced(kTri, "name = \"t\"", "n\xC3\xA4me = \"t\"")), {line(2), "non-ASCII"});
  expectMessage(caseErrorOf(replaced(kTri, "name = \"t\"", "name = \"\"\"\\\n\xC2\xA7\"\"\"")),
                {line(2), "multi-line string"});
  const std::string fine = replaced(kTri, "name = \"t\"", "name = \"\"\"caf\xC3\xA9 \"\"\"\" # \xC2\xB5 \xC3\xA9") +
                           "[material]\nradius_min = '100 \xC2\xB5m'\nradius_max = \"\"\"0.2 mm\"\"\"\n";
  EXPECT_EQ(caseErrorOf(fine), "");
  EXPECT_EQ(Case::fromText(fine, "t.toml").name(), "caf\xC3\xA9 \"");
  EXPECT_DOUBLE_EQ(Case::fromText(fine, "t.toml").number("material.radius_min"), 100e-6);
  // A byte order mark is not text.
  EXPECT_EQ(caseErrorOf("\xEF\xBB\xBF" + kTri), "");
  // Quoted keys, arrays and inline tables keep any character in their strings.
  for (const char* text : {"\"\xC2\xB5\" = 1\n", "x = [1,\n\"\xC2\xB5\",\n'\xC2\xB5']\n",
                           "x = {a = 1, b = \"\xC2\xB5\"}\n", "[\"\xC3\xA9\"]\n", "1=\"\xC2\xB5\"\n"})
    EXPECT_EQ(caseErrorOf(kTri + "[material]\n" + text).find("non-ASCII"), std::string::npos) << text;
  // A --set value is text when it is not TOML, as "0.1 µm" unquoted is.
  EXPECT_DOUBLE_EQ(Case::fromText(kTri, "t.toml", {"material.radius_min=100 \xC2\xB5m"}).number("material.radius_min"),
                   100e-6);
  // In a bare value a quote is part of the value, not the start of a string.
  expectMessage(caseErrorOf(kTri + "[material]\nfriction = 1\"\xC2\xB5\"\n"), {line(18), "non-ASCII"});
}

TEST(CaseErrors, MissingFile) {
  try {
    Case::fromFile("/nonexistent/case.toml");
    FAIL() << "a missing file was read";
  } catch (const CaseError& e) {
    expectMessage(e.what(), {"/nonexistent/case.toml", "cannot read"});
  }
}

// ---- defaults and overrides

TEST(CaseFile, DefaultsFillIn) {
  const Case c = Case::fromText(kTri, "t.toml");
  EXPECT_EQ(c.name(), "t");
  EXPECT_EQ(c.test(), dem::kTriaxial);
  EXPECT_EQ(c.integer("case.seed"), 1);
  EXPECT_DOUBLE_EQ(c.number("material.density"), 2500.0);
  EXPECT_DOUBLE_EQ(c.number("material.contact_modulus"), 2e9);
  EXPECT_DOUBLE_EQ(c.number("material.friction"), 0.475);
  EXPECT_DOUBLE_EQ(c.number("material.radius_min"), 0.125e-3);
  EXPECT_EQ(c.text("material.size_distribution"), "uniform_by_number");
  EXPECT_TRUE(c.list("material.grading_diameters").empty());
  EXPECT_TRUE(c.isAuto("walls.stiffness"));
  EXPECT_DOUBLE_EQ(c.number("numerics.time_step"), 2e-5);
  EXPECT_TRUE(c.isAuto("numerics.mass_scale"));
  EXPECT_DOUBLE_EQ(c.number("consolidation.tolerance"), 0.01);
  EXPECT_DOUBLE_EQ(c.number("loading.locked_fraction"), 0.5);
  EXPECT_DOUBLE_EQ(c.number("triaxial.final_axial_strain"), 0.2);
  EXPECT_TRUE(c.flag("output.snapshot_contacts"));
  EXPECT_DOUBLE_EQ(c.number("output.checkpoint_interval"), 600.0);
  // Values the file gave.
  EXPECT_DOUBLE_EQ(c.number("apparatus.diameter"), 0.01);
  EXPECT_DOUBLE_EQ(c.number("triaxial.axial_strain_rate"), 0.01);
  // Every key of the test is in the resolved case, and no other.
  const std::string resolved = c.resolvedToml();
  for (const KeySpec& k : caseKeys()) {
    const std::string key = "\n" + std::string(k.path.substr(k.path.find('.') + 1)) + " = ";
    const std::string section = "[" + std::string(k.path.substr(0, k.path.find('.'))) + "]";
    if (k.tests & dem::kTriaxial) {
      EXPECT_NE(resolved.find(key), std::string::npos) << k.path;
    } else if (resolved.find(section) != std::string::npos) {
      EXPECT_EQ(resolved.find(key, resolved.find(section)), std::string::npos) << k.path;
    }
  }
  EXPECT_THROW(c.number("apparatus.rings"), std::logic_error);
}

TEST(CaseFile, SetOverridesWinOverTheFile) {
  const std::string file = kTri + "[material]\nfriction = 0.3\nradius_min = \"0.2 mm\"\nradius_max = \"0.3 mm\"\n";
  EXPECT_DOUBLE_EQ(Case::fromText(file, "t.toml").number("material.friction"), 0.3);
  const Case c = Case::fromText(
      file, "t.toml",
      {"material.friction=0.6", "material.radius_min=0.1 mm", "material.radius_max=\"0.15 mm\"", "case.name=other name",
       "case.seed=9", "output.snapshot_contacts=false", "numerics.mass_scale=auto", "material.friction=0.55"});
  EXPECT_DOUBLE_EQ(c.number("material.friction"), 0.55);  // the last --set of a key wins
  EXPECT_DOUBLE_EQ(c.number("material.radius_min"), 0.1e-3);
  EXPECT_DOUBLE_EQ(c.number("material.radius_max"), 0.15e-3);
  EXPECT_EQ(c.name(), "other name");
  EXPECT_EQ(c.integer("case.seed"), 9);
  EXPECT_FALSE(c.flag("output.snapshot_contacts"));
  EXPECT_TRUE(c.isAuto("numerics.mass_scale"));
  // A --set may change the test, and the keys that must be present with it.
  const Case s = Case::fromText(replaced(kTri, "[triaxial]\naxial_strain_rate = \"1 %/s\"\n", ""), "t.toml",
                                {"case.test=static_simple_shear", "static_shear.strain_rate=0.5 %/s"});
  EXPECT_EQ(s.test(), kStaticSimpleShear);
  EXPECT_EQ(s.integer("apparatus.rings"), 14);
}

// A checkpoint or result written before a key existed still belongs to the
// case, as long as the key is at its default; a changed value does not.
TEST(CaseFile, AStoredCaseWithoutANewerDefaultKeyIsTheSameCase) {
  const Case c = Case::fromText(kTri, "t.toml");
  const std::string resolved = c.resolvedToml();
  auto without = [&](const std::string& line) {
    const std::size_t at = resolved.find("\n" + line + "\n");
    EXPECT_NE(at, std::string::npos) << line;
    return resolved.substr(0, at) + resolved.substr(at + line.size() + 1);
  };
  EXPECT_TRUE(isSameCase(resolved, c));
  EXPECT_TRUE(isSameCase(without("tolerance = \"1 %\""), c));  // consolidation.tolerance, at its default
  EXPECT_FALSE(
      isSameCase(without("tolerance = \"1 %\""), Case::fromText(kTri, "t.toml", {"consolidation.tolerance=2 %"})));
  EXPECT_FALSE(isSameCase(resolved, Case::fromText(kTri, "t.toml", {"material.friction=0.3"})));
  EXPECT_FALSE(isSameCase(resolved + "[retired]\nkey = 1\n", c));  // a key the table no longer has
  // A step limit or checkpoint interval may change between a run and its resume.
  EXPECT_TRUE(isSameCase(resolved, Case::fromText(kTri, "t.toml", {"consolidation.max_steps=3000000"})));
  EXPECT_TRUE(isSameCase(resolved, Case::fromText(kTri, "t.toml", {"output.checkpoint_interval=60 s"})));
  EXPECT_FALSE(isSameCase("not toml = = =", c));
}

TEST(CaseFile, PreparationLeavesOutOnlyWhatActsFromTheStartOfShear) {
  const Case c = Case::fromText(kTri, "t.toml");
  const std::string key = preparationKey(c);
  EXPECT_EQ(key.size(), 16u);
  // Shear-only keys and the run's name: the same specimen.
  for (const char* same : {"triaxial.axial_strain_rate=0.5 %/s", "loading.record_every=100", "case.name=other",
                           "numerics.max_inertial_number=2e-3", "numerics.shear_time_step=1e-6 s",
                           "output.snapshot_every=100", "output.checkpoint_interval=60 s"})
    EXPECT_EQ(preparationKey(Case::fromText(kTri, "t.toml", {same})), key) << same;
  // Anything that acts before: another specimen.
  for (const char* other :
       {"case.seed=2", "material.friction=0.3", "consolidation.stress=200 kPa", "specimen.porosity=0.41",
        "numerics.time_step=1e-6 s", "consolidation.tolerance=2 %", "output.snapshot_contacts=false",
        "loading.locked_fraction=10 %"})  // cyclic cases lock rotations in their holds
    EXPECT_NE(preparationKey(Case::fromText(kTri, "t.toml", {other})), key) << other;
}

// ---- round trips

namespace {

void expectRoundTrip(const Case& c, const std::string& what) {
  const std::string resolved = c.resolvedToml();
  std::string again;
  try {
    again = Case::fromText(resolved, "resolved.toml").resolvedToml();
  } catch (const CaseError& e) {
    FAIL() << what << ": the resolved case does not read back: " << e.what() << "\n" << resolved;
  }
  EXPECT_EQ(again, resolved) << what;
}

// Every key a triaxial case can hold, none at its default.
const std::string kTriFull = R"([case]
name = "every key"
test = "triaxial"
seed = 77

[material]
density = "2.65 g/cm^3"
contact_modulus = "1.5 GPa"
stiffness_ratio = 1.5
friction = 0.6
local_damping = 0.5
radius_min = "0.2 mm"
radius_max = "0.4 mm"
size_distribution = "grading"
grading_diameters = ["0.2 mm", "500 um", "0.08 cm"]
grading_passing = [0, "40 %", 1]

[walls]
stiffness = "2 MN/m"
cap_friction = 0.3
side_friction = 0.1

[apparatus]
diameter = "1 cm"
height = "20 mm"

[specimen]
porosity = "38 %"
porosity_tolerance = "0.5 %"
porosity_control = "none"
porosity_region = "interior"
porosity_rounds = 6
round_unbalanced_ratio = 0.03
generation_porosity = 0.36
growth_friction = 0.2
consolidation_friction = 0.1
initial_size_fraction = 0.6
growth_stages = 30
steps_per_stage = 150
max_settle_steps = 5000

[numerics]
time_step = "1 us"
shear_time_step = "0.5 us"
mass_scale = 100
time_step_safety = 0.4
skin = "0.03 mm"
max_inertial_number = 2e-3
max_overlap = "5 %"

[consolidation]
stress = "0.2 MPa"
tolerance = 0.005
unbalanced_ratio = 2e-3
servo_relaxation = 0.3
max_steps = 500000

[loading]
locked_fraction = 0.25
record_every = 250

[triaxial]
axial_strain_rate = "6 %/min"
final_axial_strain = 0.15

[output]
snapshot_every = 1000
snapshot_contacts = false
checkpoint_steps = 1000
checkpoint_interval = "5 min"
log_interval = "10 s"
)";

// The keys of the two simple shear tests that a triaxial case cannot hold.
const std::string kStaticFull = R"([case]
name = "static"
test = "static_simple_shear"
[material]
size_distribution = "uniform_by_volume"
[apparatus]
diameter = "10 mm"
height = "5 mm"
rings = 10
[specimen]
porosity = 0.4
[numerics]
time_step = "auto"
mass_scale = 4
[consolidation]
stress = "100 kPa"
[static_shear]
strain_rate = "0.5 %/s"
final_strain = "20 %"
)";

const std::string kCyclicFull = R"([case]
name = "cyclic"
test = "cyclic_simple_shear"
[apparatus]
diameter = "10 mm"
height = "5 mm"
rings = 8
[specimen]
porosity = 0.4
[consolidation]
stress = "100 kPa"
hold_drift = 1e-5
hold_tolerance = "3 %"
hold_rounds = 3
[cyclic]
strain_amplitude = "0.2 %"
frequency = "0.5 Hz"
max_cycles = 20
stop_ue = 0.9
liquefaction_ue = "80 %"
)";

// The resolved case as key -> written value.
std::map<std::string, std::string> resolvedValues(const Case& c) {
  std::map<std::string, std::string> out;
  std::istringstream in(c.resolvedToml());
  std::string section, l;
  while (std::getline(in, l)) {
    if (l.empty()) continue;
    if (l.front() == '[') {
      section = l.substr(1, l.size() - 2);
      continue;
    }
    const auto eq = l.find(" = ");
    out[section + "." + l.substr(0, eq)] = l.substr(eq + 3);
  }
  return out;
}

// The smallest case of a test: only its required keys.
std::string minimalOf(const std::string& test) {
  std::string s = "[case]\nname = \"m\"\ntest = \"" + test +
                  "\"\n[apparatus]\ndiameter = \"10 mm\"\nheight = \"5 mm\"\n[specimen]\nporosity = 0.4\n"
                  "[consolidation]\nstress = \"100 kPa\"\n";
  if (test == "triaxial") s += "[triaxial]\naxial_strain_rate = \"1 %/s\"\n";
  if (test == "static_simple_shear") s += "[static_shear]\nstrain_rate = \"1 %/s\"\n";
  if (test == "cyclic_simple_shear") s += "[cyclic]\nstrain_amplitude = \"0.3 %\"\n";
  return s;
}

bool isSweepFile(const fs::path& p) {
  std::ifstream in(p);
  std::string l;
  while (std::getline(in, l))
    if (l.rfind("[sweep]", 0) == 0) return true;
  return false;
}

}  // namespace

TEST(CaseRoundTrip, EveryCaseFileInCases) {
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(fs::path(DEM_SOURCE_DIR) / "cases")) {
    if (!entry.is_regular_file() || entry.path().extension() != ".toml") continue;
    if (isSweepFile(entry.path())) continue;  // a list of cases, not a case
    ++files;
    SCOPED_TRACE(entry.path().string());
    const Case c = Case::fromFile(entry.path());
    expectRoundTrip(c, entry.path().string());
  }
  EXPECT_GT(files, 0) << "no case files under " << DEM_SOURCE_DIR << "/cases";
}

TEST(CaseRoundTrip, EveryKeySetAwayFromItsDefault) {
  std::map<std::string, bool> covered;
  for (const std::string* text : {&kTriFull, &kStaticFull, &kCyclicFull}) {
    const Case c = Case::fromText(*text, "full.toml");
    expectRoundTrip(c, c.testName());
    const auto full = resolvedValues(c);
    const auto minimal = resolvedValues(Case::fromText(minimalOf(c.testName()), "minimal.toml"));
    for (const auto& [key, value] : full)
      if (findKey(key)->default_text.empty() || minimal.at(key) != value) covered[key] = true;
  }
  // A new key must join one of the cases above.
  for (const KeySpec& k : caseKeys()) EXPECT_TRUE(covered[std::string(k.path)]) << k.path << " is never set";
}

TEST(CaseRoundTrip, AwkwardValues) {
  // Quotes, backslashes and control characters in text; a whole number too
  // large for a TOML integer; minus zero; the extremes of each range.
  const std::string file = kTri + R"([material]
stiffness_ratio = 1.2345678901234568e20
local_damping = -0.0
contact_modulus = "1e290 GPa"
density = "1e-300 kg/m^3"
grading_passing = ["-0 %", 1e-320, 1]
radius_min = "4.9e-324 m"
[walls]
side_friction = 10
[loading]
locked_fraction = "-0 %"
[output]
checkpoint_steps = 1000000000000000
)";
  const Case c = Case::fromText(file, "t.toml",
                                {"case.name=\"say \\\"hi\\\"\\\\ \\n\\t\\u0001\\u007F ü\"",
                                 "case.seed=9000000000000000", "specimen.porosity=90 %"});
  EXPECT_EQ(c.name(), "say \"hi\"\\ \n\t\x01\x7f ü");
  expectRoundTrip(c, "awkward values");
  const std::string resolved = c.resolvedToml();
  EXPECT_NE(resolved.find("local_damping = 0\n"), std::string::npos) << resolved;
}

// ---- the command line

namespace {

struct CliResult {
  int status = -1;
  std::string out, err;
};

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh folder for one test.
fs::path testDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(DEM_TEST_OUTPUT_DIR) / "case_cli" / (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Runs `dem <args>` (a shell line) in `dir`.
CliResult runDem(const fs::path& dir, const std::string& args) {
  const std::string cmd =
      "cd '" + dir.string() + "' && '" + std::string(DEM_BINARY) + "' " + args + " >stdout.txt 2>stderr.txt";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = readText(dir / "stdout.txt");
  r.err = readText(dir / "stderr.txt");
  return r;
}

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// The refusal every error path ends in: non-zero, nothing on standard output,
// one line "dem: error: ..." on standard error.
void expectOneErrorLine(const CliResult& r, std::initializer_list<std::string> parts) {
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(r.out, "");
  // "dem: error: ", some text, one newline, at the end (no std::regex: g++ 12 warns inside it).
  const std::string head = "dem: error: ";
  const bool one_line = r.err.size() > head.size() + 1 && r.err.compare(0, head.size(), head) == 0 &&
                        r.err.find('\n') == r.err.size() - 1;
  EXPECT_TRUE(one_line) << "stderr: " << r.err;
  for (const std::string& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "'" << p << "' not in: " << r.err;
}

const std::string kQuickCase = std::string(DEM_SOURCE_DIR) + "/cases/quick/cdss_quick.toml";
// cdss_quick shrunk to a couple of hundred spheres.
const std::string kTiny = "'" + kQuickCase +
                          "' --set 'apparatus.diameter=2.4 mm' --set 'apparatus.height=1.2 mm' --set apparatus.rings=4 "
                          "--set 'material.radius_min=0.1 mm' --set 'material.radius_max=0.15 mm'";

}  // namespace

TEST(Cli, CheckPrintsTheResolvedCase) {
  const fs::path dir = testDir();
  const CliResult r = runDem(dir, "check '" + kQuickCase + "'");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(r.out.rfind(Case::fromFile(kQuickCase).resolvedToml(), 0), 0u) << r.out;
}

TEST(Cli, CheckOnABadFileIsOneErrorLine) {
  const fs::path dir = testDir();
  const std::pair<std::string, std::string> bad[] = {
      {replaced(kTri, "[apparatus]", "[apparatus"), "bad.toml:5"},
      {kTri + "[material]\nfrictoin = 0.5\n", "material.frictoin"},
      {replaced(kTri, "diameter = \"10 mm\"", "diameter = 10"), "apparatus.diameter"},
      {replaced(kTri, "test = \"triaxial\"", "test = \"tri\\naxial\""), "case.test"},
      {replaced(kTri, "stress = \"100 kPa\"\n", ""), "consolidation.stress"},
  };
  for (const auto& [text, part] : bad) {
    writeText(dir / "bad.toml", text);
    expectOneErrorLine(runDem(dir, "check bad.toml"), {"bad.toml", part});
  }
  expectOneErrorLine(runDem(dir, "check missing.toml"), {"missing.toml", "cannot read"});
  expectOneErrorLine(runDem(dir, "check " + kTiny + " --set material.fricton=1"), {"material.fricton"});
}

TEST(Cli, KeysMarkdownIsTheKeyTable) {
  const CliResult r = runDem(testDir(), "keys --markdown");
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out, keysMarkdown());
}

TEST(Cli, RunRefusesZeroThreads) {
  const fs::path dir = testDir();
  const CliResult r = runDem(dir, "run " + kTiny + " --threads 0 --out run");
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(">= 1"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "run"));
}

TEST(Cli, RunRefusesAnUnwritableOutputFolder) {
  const fs::path dir = testDir();
  // Tests run as root, so a read-only folder would not stop them: a path under a regular file does.
  writeText(dir / "blocker", "not a folder\n");
  expectOneErrorLine(runDem(dir, "run " + kTiny + " --out blocker/run"), {"blocker/run", "output folder"});
  EXPECT_TRUE(fs::is_regular_file(dir / "blocker"));
  EXPECT_FALSE(fs::exists(dir / "blocker" / "run" / "result.h5"));
}

TEST(Cli, RunAndCheckRefuseAStepFarAboveTheCriticalOne) {
  const fs::path dir = testDir();
  const std::string step = " --set 'numerics.time_step=1 s' --set numerics.mass_scale=1";
  // Refused from the case alone: before the folder is made, let alone a specimen grown.
  expectOneErrorLine(runDem(dir, "run " + kTiny + step + " --out run"),
                     {"numerics.time_step = 1 s", "critical step", "numerics.mass_scale"});
  EXPECT_FALSE(fs::exists(dir / "run"));
  expectOneErrorLine(runDem(dir, "check " + kTiny + step), {"numerics.time_step = 1 s", "critical step"});
  // With mass_scale auto the same step is made stable by scaling, and check accepts it.
  EXPECT_EQ(runDem(dir, "check " + kTiny + " --set 'numerics.time_step=1 s'").status, 0);
}

TEST(Cli, RunRefusesABadCaseBeforeMakingTheFolder) {
  const fs::path dir = testDir();
  expectOneErrorLine(runDem(dir, "run " + kTiny + " --set material.friction=20 --out run"),
                     {"material.friction", "out of range"});
  expectOneErrorLine(runDem(dir, "run " + kTiny + " --set material.friction --out run"), {"key=value"});
  expectOneErrorLine(runDem(dir, "run missing.toml --out run"), {"missing.toml"});
  EXPECT_FALSE(fs::exists(dir / "run"));
}

TEST(Cli, RunRefusesACaseNameThatIsNotAFolderNameWithoutOut) {
  const fs::path dir = testDir();
  for (const char* name : {"../escape", "a/b", ".."}) {  // empty: refused by the case parser
    expectOneErrorLine(runDem(dir, "run " + kTiny + " --set 'case.name=\"" + std::string(name) + "\"'"),
                       {"case.name", "--out"});
  }
  EXPECT_FALSE(fs::exists(dir / "out"));
  EXPECT_FALSE(fs::exists(dir.parent_path() / "escape"));
}

// cases/README.md's key reference is what `dem keys --markdown` prints
// (scripts/update-case-docs rewrites it).
TEST(CaseDocs, ReadmeKeyReferenceIsCurrent) {
  const std::string readme = readText(fs::path(DEM_SOURCE_DIR) / "cases" / "README.md");
  const std::string begin = "<!-- keys:begin -->\n", end = "<!-- keys:end -->";
  const auto b = readme.find(begin), e = readme.find(end);
  ASSERT_NE(b, std::string::npos) << "cases/README.md has no " << begin;
  ASSERT_NE(e, std::string::npos) << "cases/README.md has no " << end;
  ASSERT_LT(b, e);
  const CliResult r = runDem(testDir(), "keys --markdown");
  ASSERT_EQ(r.status, 0);
  EXPECT_EQ(readme.substr(b + begin.size(), e - b - begin.size()), r.out)
      << "cases/README.md's key reference is out of date: run scripts/update-case-docs";
}
