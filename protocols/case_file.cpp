#include "case_file.h"

#include <toml++/toml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace dem {

namespace {

std::string where(std::string_view source, const toml::node& node) {
  std::ostringstream s;
  s << source << ':' << node.source().begin.line;
  return s.str();
}

std::string allowedText(const KeySpec& k) {
  switch (k.kind) {
    case KeyKind::Quantity: {
      std::string t =
          k.dimension == Dimension::Dimensionless ? "a plain number"
          : k.dimension == Dimension::Fraction
              ? "a plain number or a percentage (\"30 %\")"
              : "a quoted number with a unit (" + acceptedUnits(k.dimension) + "), e.g. \"" +
                    (k.default_text.empty() || k.default_text == "auto" ? "1 " + std::string(siUnit(k.dimension))
                                                                        : std::string(k.default_text)) +
                    "\"";
      if (k.allow_auto) t += ", or \"auto\"";
      return t;
    }
    case KeyKind::Integer:
      return "a whole number";
    case KeyKind::Boolean:
      return "true or false";
    case KeyKind::Text:
      return "a quoted text";
    case KeyKind::Choice: {
      std::string t = "one of ";
      for (char c : k.choices) t += c == '|' ? std::string(", ") : std::string(1, c);
      return t;
    }
    case KeyKind::QuantityList:
      return "an array of quantities (" + acceptedUnits(k.dimension) + ")";
  }
  return "";
}

std::string rangeText(const KeySpec& k) {
  std::ostringstream s;
  const bool has_min = k.min > -1e299, has_max = k.max < 1e299;
  const bool si = k.kind == KeyKind::Quantity || k.kind == KeyKind::QuantityList;
  auto show = [&](double v) {
    return si ? formatQuantity(v, k.dimension) : formatQuantity(v, Dimension::Dimensionless);
  };
  if (has_min && has_max)
    s << "between " << show(k.min) << (k.min_exclusive ? " (excluded)" : "") << " and " << show(k.max);
  else if (has_min)
    s << (k.min_exclusive ? "above " : "at least ") << show(k.min);
  else if (has_max)
    s << "at most " << show(k.max);
  return s.str();
}

void checkRange(const KeySpec& k, double v, const std::string& origin, const std::string& shown) {
  const bool below = k.min_exclusive ? !(v > k.min) : !(v >= k.min);
  if (below || !(v <= k.max))
    throw CaseError(origin + ": " + std::string(k.path) + " = " + shown + " is out of range; it must be " +
                    rangeText(k));
}

// -0 and 0 are one value to a user, and a plain -0 reads back as the integer 0:
// keep +0 so that a resolved case reads back the same.
double positiveZero(double v) { return v == 0.0 ? 0.0 : v; }

double quantityFromNode(const KeySpec& k, const toml::node& node, const std::string& origin) {
  if (const auto* s = node.as_string()) {
    try {
      return positiveZero(parseQuantity(s->get(), k.dimension));
    } catch (const UnitError& e) {
      throw CaseError(origin + ": " + std::string(k.path) + ": " + e.what());
    }
  }
  if (node.is_number()) {
    const double v =
        node.is_integer() ? static_cast<double>(node.as_integer()->get()) : node.as_floating_point()->get();
    if (k.dimension == Dimension::Dimensionless || k.dimension == Dimension::Fraction) return positiveZero(v);
    throw CaseError(origin + ": " + std::string(k.path) + " = " + formatQuantity(v, Dimension::Dimensionless) +
                    " has no unit; write it as " + allowedText(k));
  }
  throw CaseError(origin + ": " + std::string(k.path) + " must be " + allowedText(k));
}

// Fills `v` from one TOML value; `origin` names where it came from.
void readValue(const KeySpec& k, const toml::node& node, const std::string& origin, CaseValue& v) {
  v.spec = &k;
  v.origin = origin;
  v.is_auto = false;
  const std::string path(k.path);
  switch (k.kind) {
    case KeyKind::Quantity: {
      if (k.allow_auto && node.is_string() && node.as_string()->get() == "auto") {
        v.is_auto = true;
        return;
      }
      v.number = quantityFromNode(k, node, origin);
      checkRange(k, v.number, origin, node.is_string() ? node.as_string()->get() : formatCaseValue(v));
      return;
    }
    case KeyKind::Integer: {
      if (!node.is_integer()) throw CaseError(origin + ": " + path + " must be " + allowedText(k));
      v.integer = node.as_integer()->get();
      checkRange(k, static_cast<double>(v.integer), origin, std::to_string(v.integer));
      return;
    }
    case KeyKind::Boolean:
      if (!node.is_boolean()) throw CaseError(origin + ": " + path + " must be " + allowedText(k));
      v.flag = node.as_boolean()->get();
      return;
    case KeyKind::Text:
      if (!node.is_string()) throw CaseError(origin + ": " + path + " must be " + allowedText(k));
      v.text = node.as_string()->get();
      if (v.text.empty()) throw CaseError(origin + ": " + path + " must not be empty");
      return;
    case KeyKind::Choice: {
      if (!node.is_string()) throw CaseError(origin + ": " + path + " must be " + allowedText(k));
      v.text = node.as_string()->get();
      const std::string choices = "|" + std::string(k.choices) + "|";
      if (v.text.find('|') != std::string::npos || choices.find("|" + v.text + "|") == std::string::npos)
        throw CaseError(origin + ": " + path + " = \"" + v.text + "\" is not allowed; it must be " + allowedText(k));
      return;
    }
    case KeyKind::QuantityList: {
      const auto* array = node.as_array();
      if (array == nullptr) throw CaseError(origin + ": " + path + " must be " + allowedText(k));
      v.list.clear();
      for (const toml::node& item : *array) {
        const double q = quantityFromNode(k, item, origin);
        checkRange(k, q, origin,
                   item.is_string() ? item.as_string()->get() : formatQuantity(q, Dimension::Dimensionless));
        v.list.push_back(q);
      }
      return;
    }
  }
}

// toml++ 3.3 reaches __builtin_unreachable when it tests some non-ASCII
// characters for whitespace (marzer/tomlplusplus#190, #295): outside strings
// and comments, where TOML allows ASCII only, and after a backslash (and
// whitespace) in a multi-line string. Such bytes are refused here first. A
// quote opens a string only where a key or value starts: inside a bare value
// ("1'µ") toml++ scans on to the next separator.
void refuseNonAsciiOutsideStrings(std::string_view text, std::string_view source) {
  enum class In { Code, Comment, Basic, Literal, MultiBasic, MultiLiteral } in = In::Code;
  bool value_next = false;  // a value, not a key, starts at the next token
  bool bare_value = false;  // inside a bare value (number, date, boolean)
  std::string open;         // brackets: '[' array, '{' inline table, 'h' table header
  auto nonAscii = [](char c) { return static_cast<unsigned char>(c) >= 0x80; };
  auto at = [&](std::size_t i, std::string_view s) { return text.substr(i, s.size()) == s; };
  // A closing ''' or """ may follow up to two quotes that belong to the string.
  auto closeRun = [&](std::size_t i, char q) {
    std::size_t n = 3;
    while (n < 5 && i + n < text.size() && text[i + n] == q) ++n;
    return i + n - 1;
  };
  int line = 1;
  auto fail = [&](std::string_view what) {
    throw CaseError(std::string(source) + ':' + std::to_string(line) + ": not valid TOML: " + std::string(what));
  };
  const std::size_t start = at(0, "\xEF\xBB\xBF") ? 3 : 0;  // a UTF-8 byte order mark
  for (std::size_t i = start; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      // A comment ends here, and so does an unterminated one-line string (toml++ reports it).
      if (in == In::Comment || in == In::Basic || in == In::Literal) in = In::Code;
      if (in == In::Code) {
        bare_value = false;
        if (open.empty()) value_next = false;
      }
      continue;
    }
    switch (in) {
      case In::Code:
        if (nonAscii(c)) fail("a non-ASCII character outside quotes; text, and units such as \"0.1 µm\", go in quotes");
        if (c == ' ' || c == '\t' || c == '\r') {
          bare_value = false;
        } else if (c == '#') {
          in = In::Comment, bare_value = false;
        } else if (c == ']' || c == '}' || c == ',') {
          bare_value = false;
          if (c != ',' && !open.empty()) open.pop_back();
          if (c == ']' && at(i + 1, "]") && open.empty()) ++i;  // [[header]]
          value_next = !open.empty() && open.back() == '[';
        } else if (bare_value) {
          // Part of the bare value, quotes and '=' included.
        } else if (c == '[' && !value_next && open.empty()) {
          open += 'h';
          if (at(i + 1, "[")) ++i;
        } else if (c == '[' || c == '{') {
          open += c;
          value_next = c == '[';
        } else if (c == '=') {
          value_next = true;
        } else if (at(i, R"(""")")) {
          in = In::MultiBasic, i += 2;
        } else if (at(i, "'''")) {
          in = In::MultiLiteral, i += 2;
        } else if (c == '"') {
          in = In::Basic;
        } else if (c == '\'') {
          in = In::Literal;
        } else if (value_next) {
          bare_value = true;
        }
        break;
      case In::Comment:
        break;
      case In::Basic:
        if (c == '\\' && i + 1 < text.size() && text[i + 1] != '\n') {
          ++i;
        } else if (c == '"') {
          in = In::Code;
        }
        break;
      case In::Literal:
        if (c == '\'') in = In::Code;
        break;
      case In::MultiBasic:
        if (c == '\\') {
          std::size_t j = i + 1;
          while (j < text.size() && (text[j] == ' ' || text[j] == '\t' || text[j] == '\r' || text[j] == '\n')) ++j;
          if (j < text.size() && nonAscii(text[j]))
            fail("a backslash (and whitespace) before a non-ASCII character in a multi-line string is not supported");
          if (i + 1 < text.size() && text[i + 1] != '\n') ++i;
        } else if (at(i, R"(""")")) {
          in = In::Code, i = closeRun(i, '"');
        }
        break;
      case In::MultiLiteral:
        if (at(i, "'''")) in = In::Code, i = closeRun(i, '\'');
        break;
    }
  }
}

toml::table parseToml(std::string_view text, std::string_view source) {
  refuseNonAsciiOutsideStrings(text, source);
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ':' << e.source().begin.line << ": not valid TOML: " << e.description();
    throw CaseError(s.str());
  }
}

// Walks the file's tables, reading every key and refusing unknown ones.
void readTable(const toml::table& table, const std::string& prefix, std::string_view source,
               std::map<std::string, CaseValue, std::less<>>& out) {
  for (auto&& [key, node] : table) {
    const std::string path = prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    const std::string origin = where(source, node);
    if (const auto* sub = node.as_table()) {
      if (!prefix.empty()) throw CaseError(origin + ": [" + path + "] is nested too deep; sections hold keys only");
      bool known_section = false;
      for (const KeySpec& k : caseKeys())
        if (k.path.substr(0, k.path.find('.')) == path) known_section = true;
      if (!known_section) {
        std::string sections;
        std::string_view last;
        for (const KeySpec& k : caseKeys()) {
          const std::string_view s = k.path.substr(0, k.path.find('.'));
          if (s != last) sections += (sections.empty() ? "" : ", ") + std::string(s), last = s;
        }
        throw CaseError(origin + ": unknown section [" + path + "]; sections are " + sections);
      }
      readTable(*sub, path, source, out);
      continue;
    }
    const KeySpec* spec = findKey(path);
    if (spec == nullptr) {
      if (prefix.empty())
        throw CaseError(origin + ": key '" + path + "' must sit in a section ([case], [material], ...)");
      std::string known;
      for (const KeySpec& k : caseKeys())
        if (k.path.substr(0, k.path.find('.')) == prefix)
          known += (known.empty() ? "" : ", ") + std::string(k.path.substr(k.path.find('.') + 1));
      throw CaseError(origin + ": unknown key '" + path + "'; [" + prefix + "] holds " + known +
                      " (cases/README.md lists every key)");
    }
    readValue(*spec, node, origin, out[path]);
  }
}

// A --set value: TOML if it parses as a TOML value, else bare text.
void applyOverride(const std::string& assignment, std::map<std::string, CaseValue, std::less<>>& out) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw CaseError("--set " + assignment + ": write it as key=value, e.g. --set material.friction=0.5");
  const std::string path = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const KeySpec* spec = findKey(path);
  if (spec == nullptr)
    throw CaseError("--set " + assignment + ": unknown key '" + path + "' (cases/README.md lists every key)");
  toml::table parsed;
  bool as_toml = true;
  try {
    // "0.1 µm" unquoted is text, and must not reach toml++ (see refuseNonAsciiOutsideStrings).
    refuseNonAsciiOutsideStrings("v = " + value, "--set");
    parsed = toml::parse("v = " + value);
  } catch (const CaseError&) {
    as_toml = false;
  } catch (const toml::parse_error&) {
    as_toml = false;
  }
  if (!as_toml) {
    parsed = toml::table{};
    parsed.insert("v", value);
  }
  readValue(*spec, *parsed.get("v"), "--set " + path, out[path]);
}

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(path.string() + ": cannot read the case file (missing or not readable)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A plain number as TOML reads it back: bare digits are a TOML integer, which
// must fit 64 bits, so very large whole numbers are written with an exponent.
std::string tomlNumber(double v) {
  std::string s = formatQuantity(v, Dimension::Dimensionless);
  if (s.find_first_of(".eEn") == std::string::npos && std::abs(v) >= 9.0e18) {
    std::array<char, 64> buf{};
    const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::scientific);
    s.assign(buf.data(), r.ptr);
  }
  return s;
}

// A TOML basic string: quotes, backslashes and control characters escaped.
std::string tomlString(const std::string& text) {
  std::string s = "\"";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      s += '\\';
      s += c;
    } else if (c == '\n') {
      s += "\\n";
    } else if (c == '\t') {
      s += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04X", u);
      s += buf;
    } else {
      s += c;
    }
  }
  return s + "\"";
}

// Messages are one line on the terminal: control characters a file holds in a
// key, value or name are shown escaped.
std::string oneLine(std::string_view message) {
  std::string s;
  for (const char c : message) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      s += buf;
    } else {
      s += c;
    }
  }
  return s;
}

// The tests a key belongs to, as case.test names them: "cyclic_simple_shear".
std::string testNames(unsigned mask) {
  std::string names;
  const std::string_view choices = findKey("case.test")->choices;
  for (std::size_t begin = 0; begin <= choices.size();) {
    std::size_t end = choices.find('|', begin);
    if (end == std::string_view::npos) end = choices.size();
    const std::string_view name = choices.substr(begin, end - begin);
    if (testMaskOf(name) & mask) names += (names.empty() ? "" : ", ") + std::string(name);
    begin = end + 1;
  }
  return names;
}

bool showsAsPercent(const KeySpec& k) {
  return k.dimension == Dimension::Fraction &&
         (k.default_text.find('%') != std::string_view::npos || k.path.find("strain") != std::string_view::npos);
}

}  // namespace

std::string formatCaseValue(const CaseValue& v) {
  const KeySpec& k = *v.spec;
  auto quoted = [](const std::string& s) { return "\"" + s + "\""; };
  switch (k.kind) {
    case KeyKind::Quantity:
      if (v.is_auto) return quoted("auto");
      if (k.dimension == Dimension::Dimensionless || (k.dimension == Dimension::Fraction && !showsAsPercent(k)))
        return tomlNumber(v.number);
      return quoted(formatQuantity(v.number, k.dimension));
    case KeyKind::Integer:
      return std::to_string(v.integer);
    case KeyKind::Boolean:
      return v.flag ? "true" : "false";
    case KeyKind::Text:
    case KeyKind::Choice:
      return tomlString(v.text);
    case KeyKind::QuantityList: {
      std::string s = "[";
      for (std::size_t i = 0; i < v.list.size(); ++i) {
        if (i) s += ", ";
        s += k.dimension == Dimension::Fraction && !showsAsPercent(k) ? tomlNumber(v.list[i])
                                                                      : quoted(formatQuantity(v.list[i], k.dimension));
      }
      return s + "]";
    }
  }
  return "";
}

Case Case::fromFile(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  return fromText(readFile(path), path.string(), overrides);
}

Case Case::fromText(std::string_view toml_text, std::string_view source_name,
                    const std::vector<std::string>& overrides) {
  Case c;
  c.source_ = std::string(source_name);
  try {
    readTable(parseToml(toml_text, source_name), "", source_name, c.values_);
    for (const std::string& o : overrides) applyOverride(o, c.values_);
    c.applyDefaults();
    c.checkConsistency();
  } catch (const CaseError& e) {
    throw CaseError(oneLine(e.what()));
  }
  return c;
}

void Case::applyDefaults() {
  // The test decides which keys apply; it must be known first.
  if (!values_.count("case.test"))
    throw CaseError(source_ + ": case.test is required; it must be " + allowedText(*findKey("case.test")));
  const unsigned mask = testMaskOf(values_.at("case.test").text);
  for (const KeySpec& k : caseKeys()) {
    const std::string path(k.path);
    auto found = values_.find(path);
    if (!(k.tests & mask)) {
      if (found != values_.end())
        throw CaseError(found->second.origin + ": " + path + " does not apply to a " + values_.at("case.test").text +
                        " test (only to " + testNames(k.tests) + "); remove it");
      continue;
    }
    if (found != values_.end()) continue;
    if (k.default_text.empty())
      throw CaseError(source_ + ": " + path + " is required for a " + values_.at("case.test").text + " test (" +
                      std::string(k.meaning) + "); write it as " + allowedText(k));
    // Defaults are written as a user would write them; words and quantities with units need quotes in TOML.
    const bool quote = k.kind == KeyKind::Choice || k.kind == KeyKind::Text ||
                       (k.kind == KeyKind::Quantity &&
                        (k.default_text.find(' ') != std::string_view::npos || k.default_text == "auto"));
    // Appended, not `"..." + std::string(...)`: g++ 12 warns (-Wrestrict, falsely) on that form.
    std::string line = "v = ";
    if (quote) line += '"';
    line += k.default_text;
    if (quote) line += '"';
    const toml::table t = toml::parse(line);
    readValue(k, *t.get("v"), "default", values_[path]);
  }
}

void Case::checkConsistency() const {
  // Where a finding points: the line of the first key the user wrote (one left
  // at its default has no line), else the file.
  auto origin = [&](std::string_view path, std::string_view other) {
    for (const std::string_view p : {path, other})
      if (at(p).origin != "default") return at(p).origin;
    return source_;
  };
  auto fail = [&](std::string_view path, const std::string& what, std::string_view other = {}) {
    throw CaseError(origin(path, other.empty() ? path : other) + ": " + std::string(path) + " " + what);
  };
  if (number("material.radius_max") < number("material.radius_min"))
    fail("material.radius_max",
         "(" + formatCaseValue(at("material.radius_max")) + ") must be at least material.radius_min (" +
             formatCaseValue(at("material.radius_min")) + ")",
         "material.radius_min");
  if (text("material.size_distribution") == "grading") {
    const auto& d = list("material.grading_diameters");
    const auto& p = list("material.grading_passing");
    if (d.size() < 2 || d.size() != p.size())
      fail("material.grading_diameters", "and material.grading_passing must be arrays of the same length, at least 2",
           "material.size_distribution");
    for (std::size_t i = 1; i < d.size(); ++i)
      if (!(d[i] > d[i - 1]) || p[i] < p[i - 1])
        fail("material.grading_diameters", "must increase, with grading_passing not decreasing");
    if (std::abs(p.back() - 1.0) > 1e-12) fail("material.grading_passing", "must end at 100 %");
  }
  // With a grading curve its last diameter, not radius_max, is the largest particle.
  const double largest = text("material.size_distribution") == "grading" ? list("material.grading_diameters").back()
                                                                         : 2.0 * number("material.radius_max");
  if (number("apparatus.diameter") < 3.0 * largest || number("apparatus.height") < 3.0 * largest)
    fail("apparatus.diameter", "and apparatus.height must be at least 3 of the largest particle diameters (" +
                                   formatQuantity(largest, Dimension::Length) + ")");
}

const CaseValue& Case::at(std::string_view path) const {
  const auto it = values_.find(path);
  if (it == values_.end()) throw std::logic_error("case key '" + std::string(path) + "' is not part of this case");
  return it->second;
}

double Case::number(std::string_view path) const {
  const CaseValue& v = at(path);
  if (v.is_auto) throw std::logic_error("case key '" + std::string(path) + "' is auto: resolve it first");
  return v.number;
}
bool Case::isAuto(std::string_view path) const { return at(path).is_auto; }
std::int64_t Case::integer(std::string_view path) const { return at(path).integer; }
bool Case::flag(std::string_view path) const { return at(path).flag; }
const std::string& Case::text(std::string_view path) const { return at(path).text; }
const std::vector<double>& Case::list(std::string_view path) const { return at(path).list; }

std::string Case::resolvedToml() const { return toml(nullptr); }
std::string Case::identityToml() const { return toml(isBookkeepingKey); }

std::string Case::preparationToml() const {
  return toml([](std::string_view path) { return isBookkeepingKey(path) || isShearOnlyKey(path); });
}

std::string Case::toml(bool (*leave_out)(std::string_view path)) const {
  std::ostringstream out;
  std::string_view section;
  for (const KeySpec& k : caseKeys()) {
    const auto it = values_.find(k.path);
    if (it == values_.end() || (leave_out && leave_out(k.path))) continue;
    const std::string_view s = k.path.substr(0, k.path.find('.'));
    if (s != section) {
      out << (section.empty() ? "" : "\n") << "[" << s << "]\n";
      section = s;
    }
    out << k.path.substr(k.path.find('.') + 1) << " = " << formatCaseValue(it->second) << '\n';
  }
  return out.str();
}

bool isSameCase(std::string_view stored_resolved, const Case& current) {
  if (stored_resolved == current.resolvedToml()) return true;
  try {
    return Case::fromText(stored_resolved, "stored case").identityToml() == current.identityToml();
  } catch (const CaseError&) {
    return false;
  }
}

}  // namespace dem
