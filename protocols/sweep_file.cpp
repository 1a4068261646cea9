#include "sweep_file.h"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <fstream>
#include <sstream>

namespace dem {

namespace fs = std::filesystem;

namespace {

// More points than anyone runs in one study: a typo such as a 1000-value grid.
constexpr std::size_t kMaxPoints = 100000;
constexpr std::size_t kMaxSlug = 96;

struct Entry {
  std::string key;
  const toml::node* node = nullptr;
  std::string section;
  long line = 0, column = 0;
};

std::string at(const fs::path& file, long line) { return file.string() + ":" + std::to_string(line); }
long lineOf(const toml::node& n) { return static_cast<long>(n.source().begin.line); }

// TOML text that reads back as the same value, so a point's override gives
// the case it was validated with, in-process and through `dem run --set`.
std::string tomlText(const toml::node& n, const std::string& where) {
  if (const auto* s = n.as_string()) {
    std::string out = "\"";
    for (const char c : s->get()) {
      if (c == '"' || c == '\\') {
        out += '\\';
        out += c;
      } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
        out += buf;
      } else {
        out += c;
      }
    }
    return out + "\"";
  }
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) {
    std::array<char, 32> buf;
    const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), f->get());
    std::string out(buf.data(), end);
    // A float stays a float (case.seed = 1.0 must still be refused as not whole).
    if (out.find_first_of(".eni") == std::string::npos) out += ".0";
    return out;
  }
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t k = 0; k < a->size(); ++k) out += (k ? ", " : "") + tomlText(*a->get(k), where);
    return out + "]";
  }
  throw SweepError(where + ": dates, times and tables are not case values");
}

// The value as a person wrote it: strings without their quotes.
std::string writtenText(const toml::node& n, const std::string& where) {
  if (const auto* s = n.as_string()) return s->get();
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t k = 0; k < a->size(); ++k) out += (k ? ", " : "") + writtenText(*a->get(k), where);
    return out + "]";
  }
  return tomlText(n, where);
}

// A value in a folder name: letters, digits and . + - only ("0 %" -> "0", "2.4 mm" -> "2.4mm").
std::string slug(const std::string& written) {
  std::string out;
  for (const char c : written) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '+' || c == '-')
      out += c;
    else if (c == ',')
      out += '-';
  }
  return out.empty() ? "x" : out;
}

// A case name in a folder name: letters, digits and . + - _; anything else
// becomes - ("a b/c" -> "a-b-c").
std::string nameSlug(const std::string& name) {
  std::string out;
  for (const char c : name) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                      c == '+' || c == '-' || c == '_';
    if (keep)
      out += c;
    else if (out.empty() || out.back() != '-')
      out += '-';
  }
  return out.empty() || out == "-" ? "case" : out;
}

// Every key of a [grid], [list] or [set] table; dotted TOML keys
// (material.friction = ...) are nested tables and are flattened back.
void collect(const toml::table& table, const std::string& prefix, const std::string& section, std::vector<Entry>& out) {
  for (auto&& [key, node] : table) {
    const std::string path = prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const auto* sub = node.as_table()) {
      collect(*sub, path, section, out);
      continue;
    }
    out.push_back({path, &node, section, lineOf(node), static_cast<long>(node.source().begin.column)});
  }
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in || fs::is_directory(path))
    throw SweepError(path.string() + ": cannot read the sweep file (missing or not readable)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string readCaseText(const fs::path& file, const fs::path& sweep_file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SweepError(sweep_file.string() + ": cannot read the case file " + file.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The case file's own case.name, for folder names and the summary's case
// column; its stem where it has none (a sweep may give it, or the case is
// refused when its points are built, with Case's own message).
std::string caseNameOf(const std::string& text, const fs::path& file) {
  try {
    const toml::table doc = toml::parse(text, file.string());
    if (const auto name = doc["case"]["name"].value<std::string>()) return *name;
  } catch (const toml::parse_error&) {
  }
  return file.stem().string();
}

// A CaseError for a point, said in the sweep's terms: the line of the
// override it comes from when it names one ("--set key: ..." from Case).
std::string pointError(const Sweep& sweep, const SweepPoint& p, const std::string& case_message) {
  const std::string point =
      "point " + std::to_string(p.index + 1) + " of " + std::to_string(sweep.points.size()) + " (" + p.folder + ")";
  if (case_message.rfind("--set ", 0) == 0) {
    const std::size_t end = case_message.find_first_of(": ", 6);
    const std::string key = case_message.substr(6, end - 6);
    if (const SweepOverride* o = p.find(key)) {
      std::string rest = case_message.substr(end == std::string::npos ? case_message.size() : end);
      if (rest.rfind(": ", 0) == 0) rest.erase(0, 2);
      // Case's message starts with the key itself ("material.friction = 20 is out of range")
      // or not ("must be a plain number"): name it once either way.
      if (rest.rfind(key, 0) != 0) rest = key + " = " + o->toml + ": " + rest;
      return at(sweep.file, o->line) + ": [" + o->section + "] " + point + ": " + rest;
    }
  }
  return sweep.file.string() + ": " + point + ": " + case_message;
}

}  // namespace

std::vector<std::string> SweepPoint::assignments() const {
  std::vector<std::string> out;
  for (const SweepOverride& o : overrides) out.push_back(o.assignment());
  return out;
}

const SweepOverride* SweepPoint::find(const std::string& key) const {
  for (const SweepOverride& o : overrides)
    if (o.key == key) return &o;
  return nullptr;
}

Sweep readSweepFile(const fs::path& path) {
  Sweep sweep;
  sweep.file = path;
  const std::string source = path.string();
  toml::table doc;
  try {
    doc = toml::parse(readText(path), source);
  } catch (const toml::parse_error& e) {
    throw SweepError(at(path, static_cast<long>(e.source().begin.line)) +
                     ": not valid TOML: " + std::string(e.description()));
  }

  const toml::table* head = nullptr;
  std::vector<Entry> entries;
  for (auto&& [key, node] : doc) {
    const std::string name(key.str());
    const std::string where = at(path, lineOf(node));
    const auto* table = node.as_table();
    if (name != "sweep" && name != "grid" && name != "list" && name != "set")
      throw SweepError(where + ": unknown " + (table ? "section [" + name + "]" : "key '" + name + "'") +
                       "; a sweep file holds the sections [sweep], [grid], [list] and [set]");
    if (table == nullptr) throw SweepError(where + ": '" + name + "' must be a section: [" + name + "]");
    if (name == "sweep") {
      head = table;
      continue;
    }
    const std::size_t before = entries.size();
    collect(*table, "", name, entries);
    if (entries.size() == before)
      throw SweepError(where + ": [" + name + "] is empty; give it at least one case key, or remove it");
  }
  if (head == nullptr)
    throw SweepError(source + ": no [sweep] section; it needs at least case = \"<case file>\" (or cases = [...])");

  // [sweep]
  const toml::node* case_node = nullptr;   // case = "..."
  const toml::node* cases_node = nullptr;  // cases = [...]
  sweep.name = path.stem().string();
  for (auto&& [key, node] : *head) {
    const std::string name(key.str());
    const std::string where = at(path, lineOf(node));
    if (name != "name" && name != "case" && name != "cases")
      throw SweepError(where + ": unknown key 'sweep." + name + "'; [sweep] holds name and case (or cases)");
    if (name == "cases") {
      cases_node = &node;
      continue;
    }
    const auto* s = node.as_string();
    if (s == nullptr || s->get().empty())
      throw SweepError(where + ": sweep." + name + " must be a quoted, non-empty text" +
                       (name == "case" && node.is_array() ? "; several case files go in cases = [...]" : ""));
    if (name == "name") {
      sweep.name = s->get();
      if (sweep.name == "." || sweep.name == ".." ||
          sweep.name.find_first_of(std::string("/\\\0", 3)) != std::string::npos)
        throw SweepError(where + ": sweep.name = \"" + sweep.name +
                         "\" names the output folder; it cannot be . or .. or hold a slash");
    } else {
      case_node = &node;
    }
  }
  if (case_node != nullptr && cases_node != nullptr)
    throw SweepError(at(path, lineOf(*cases_node)) + ": [sweep] gives both case (line " +
                     std::to_string(lineOf(*case_node)) +
                     ") and cases; give one case file as case = \"...\" or several as cases = [...], not both");
  if (case_node == nullptr && cases_node == nullptr)
    throw SweepError(at(path, lineOf(*head)) +
                     ": [sweep] needs case = \"<case file>\", or cases = [\"<case file>\", ...] for several");
  sweep.multi_case = cases_node != nullptr;

  // The case files, each resolved from the sweep file's folder and named once.
  std::vector<long> case_lines;
  auto addCaseFile = [&](const std::string& text, const std::string& what, long line) {
    fs::path c = text;
    if (c.is_relative()) c = path.parent_path() / c;
    std::error_code ec;
    if (!fs::is_regular_file(c, ec))
      throw SweepError(at(path, line) + ": " + what + " = \"" + text + "\": no case file at " +
                       fs::absolute(c).lexically_normal().string() +
                       " (a relative path is read from the sweep file's folder)");
    const fs::path file = fs::canonical(c);
    for (std::size_t k = 0; k < sweep.case_files.size(); ++k)
      if (sweep.case_files[k] == file)
        throw SweepError(at(path, line) + ": " + what + " = \"" + text + "\" is " + file.string() +
                         ", already given as sweep.cases[" + std::to_string(k) + "] (line " +
                         std::to_string(case_lines[k]) + "); name each case file once");
    sweep.case_files.push_back(file);
    case_lines.push_back(line);
  };
  if (case_node != nullptr) {
    addCaseFile(case_node->as_string()->get(), "sweep.case", lineOf(*case_node));
  } else {
    const std::string where = at(path, lineOf(*cases_node));
    const auto* array = cases_node->as_array();
    if (array == nullptr)
      throw SweepError(where + ": sweep.cases must be an array of case files, e.g. cases = [\"a.toml\", \"b.toml\"]" +
                       (cases_node->is_string() ? "; a single case file can also be given as case = \"...\"" : ""));
    if (array->empty()) throw SweepError(where + ": sweep.cases is an empty list; give at least one case file");
    for (std::size_t k = 0; k < array->size(); ++k) {
      const toml::node& item = *array->get(k);
      const std::string what = "sweep.cases[" + std::to_string(k) + "]";
      const auto* s = item.as_string();
      if (s == nullptr || s->get().empty())
        throw SweepError(at(path, lineOf(item)) + ": " + what + " must be a quoted, non-empty case file path");
      addCaseFile(s->get(), what, lineOf(item));
    }
  }

  // The overrides, in file order (toml++ keeps tables sorted by key).
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.line != b.line ? a.line < b.line : a.column < b.column;
  });
  std::vector<const Entry*> grid, list, set;
  for (const Entry& e : entries) {
    const std::string where = at(path, e.line);
    const KeySpec* spec = findKey(e.key);
    if (spec == nullptr)
      throw SweepError(where + ": [" + e.section + "] unknown case key '" + e.key + "' (`dem keys` lists every key)");
    for (const Entry& other : entries)
      if (&other != &e && other.key == e.key)
        throw SweepError(where + ": [" + e.section + "] " + e.key + " is also given in [" + other.section +
                         "] at line " + std::to_string(other.line) + "; give each key in one section only");
    if (e.section == "set") {
      if (e.node->is_array() && spec->kind != KeyKind::QuantityList)
        throw SweepError(where + ": [set] " + e.key +
                         " is an array; [set] holds one fixed value per key, "
                         "an array of values to sweep goes in [grid] or [list]");
      set.push_back(&e);
      continue;
    }
    const auto* array = e.node->as_array();
    if (array == nullptr)
      throw SweepError(where + ": [" + e.section + "] " + e.key + " must be an array of the values to sweep, e.g. [" +
                       tomlText(*e.node, where) + ", ...]; a fixed value goes in [set]");
    if (array->empty())
      throw SweepError(where + ": [" + e.section + "] " + e.key + " is an empty list; give it at least one value");
    for (const toml::node& item : *array) tomlText(item, at(path, lineOf(item)) + ": [" + e.section + "] " + e.key);
    (e.section == "grid" ? grid : list).push_back(&e);
  }
  if (grid.empty() && list.empty() && !sweep.multi_case)
    throw SweepError(source +
                     ": nothing to sweep; give a [grid] (every combination) or a [list] (zipped values), "
                     "or several case files as cases = [...]");
  for (const Entry* e : list)
    if (e->node->as_array()->size() != list.front()->node->as_array()->size())
      throw SweepError(at(path, e->line) + ": [list] " + e->key + " has " +
                       std::to_string(e->node->as_array()->size()) + " values but " + list.front()->key + " (line " +
                       std::to_string(list.front()->line) + ") has " +
                       std::to_string(list.front()->node->as_array()->size()) +
                       "; every [list] key needs the same number of values (point k takes value k of each)");

  // Points per case file, then in all (the case files vary slowest).
  std::size_t per_case = 1;
  for (const Entry* e : grid) {
    per_case *= e->node->as_array()->size();
    if (per_case > kMaxPoints) break;
  }
  const std::size_t list_size = list.empty() ? 1 : list.front()->node->as_array()->size();
  if (per_case <= kMaxPoints) per_case *= list_size;
  const std::size_t count = per_case <= kMaxPoints ? per_case * sweep.case_files.size() : per_case;
  if (count > kMaxPoints)
    throw SweepError(source + ": the sweep has more than " + std::to_string(kMaxPoints) + " points; split it");

  // Folder names: the last part of each key, the whole key where two would read the same.
  std::vector<const Entry*> swept(grid);
  swept.insert(swept.end(), list.begin(), list.end());
  std::vector<std::string> labels;
  for (const Entry* e : swept) {
    sweep.swept_keys.push_back(e->key);
    const std::string last = e->key.substr(e->key.rfind('.') + 1);
    bool clash = false;
    for (const Entry* o : swept)
      if (o != e && o->key.substr(o->key.rfind('.') + 1) == last) clash = true;
    labels.push_back(clash ? e->key : last);
  }
  const std::size_t width = std::max<std::size_t>(3, std::to_string(count - 1).size());

  auto makeOverride = [&](const Entry& e, const toml::node& value) {
    const std::string where = at(path, e.line) + ": [" + e.section + "] " + e.key;
    return SweepOverride{e.key, tomlText(value, where), writtenText(value, where), e.section, lineOf(value)};
  };
  // Each case file's text (read once) and the name its points' folders start with.
  std::vector<std::string> case_texts, case_names;
  for (const fs::path& c : sweep.case_files) {
    case_texts.push_back(readCaseText(c, path));
    case_names.push_back(caseNameOf(case_texts.back(), c));
  }

  for (std::size_t index = 0; index < count; ++index) {
    SweepPoint p;
    p.index = index;
    const std::size_t case_index = index / per_case, inner = index % per_case;
    p.case_file = sweep.case_files[case_index];
    p.case_name = case_names[case_index];
    for (const Entry* e : set) p.overrides.push_back(makeOverride(*e, *e->node));
    // The grid varies slowest and its last key fastest; the list, fastest of all.
    std::size_t rest = inner / list_size;
    std::vector<SweepOverride> grid_values(grid.size());
    for (std::size_t g = grid.size(); g-- > 0;) {
      const toml::array& values = *grid[g]->node->as_array();
      grid_values[g] = makeOverride(*grid[g], *values.get(rest % values.size()));
      rest /= values.size();
    }
    p.overrides.insert(p.overrides.end(), grid_values.begin(), grid_values.end());
    for (const Entry* e : list) p.overrides.push_back(makeOverride(*e, *e->node->as_array()->get(inner % list_size)));

    // The index keeps folders unique, whatever the names and values read as.
    std::string name = std::to_string(index);
    name = std::string(width - name.size(), '0') + name;
    std::string tail = sweep.multi_case ? nameSlug(p.case_name) : "";
    for (std::size_t k = 0; k < swept.size(); ++k)
      tail += (tail.empty() ? "" : "_") + labels[k] + "=" + slug(p.find(swept[k]->key)->written);
    if (tail.size() > kMaxSlug) tail.resize(kMaxSlug);
    p.folder = name + "_" + tail;
    sweep.points.push_back(std::move(p));
  }

  // Every point's case, before anything runs.
  for (SweepPoint& p : sweep.points) {
    try {
      p.resolved = Case::fromText(case_texts[p.index / per_case], p.case_file.string(), p.assignments());
    } catch (const CaseError& e) {
      throw SweepError(pointError(sweep, p, e.what()));
    }
  }
  return sweep;
}

}  // namespace dem
