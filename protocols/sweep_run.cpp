#include "sweep_run.h"

#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "case_run.h"
#include "hdf5_handles.h"
#include "stop_request.h"
#include "sweep_jobs.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

constexpr char kSummaryFormat[] = "dem-sweep-summary";
constexpr int kSummaryVersion = 1;

std::string roundTrip(double x) {
  std::array<char, 32> buf;
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  return std::string(buf.data(), end);
}

std::string readSmallFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text;
}

// ---- the summary table

struct SummaryColumns {
  std::vector<std::pair<std::string, std::string>> scalars;  // name, unit, in first-seen order
};

SummaryColumns scalarColumns(const std::vector<PointRecord>& records) {
  SummaryColumns c;
  for (const PointRecord& r : records)
    for (const Scalar& s : r.summary) {
      bool seen = false;
      for (const auto& [name, unit] : c.scalars) seen = seen || name == s.name;
      if (!seen) c.scalars.emplace_back(s.name, s.unit);
    }
  return c;
}

const Scalar* findScalar(const PointRecord& r, const std::string& name) {
  for (const Scalar& s : r.summary)
    if (s.name == name) return &s;
  return nullptr;
}

std::string csvCell(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos &&
      (text.empty() || (text.front() != ' ' && text.back() != ' ')))
    return text;
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

void writeCsv(const fs::path& path, const Sweep& sweep, const std::vector<PointRecord>& records,
              const SummaryColumns& columns) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << "index,folder";
    if (sweep.multi_case) out << ",case";
    for (const std::string& k : sweep.swept_keys) out << ',' << csvCell(k);
    out << ",status,message";
    for (const auto& [name, unit] : columns.scalars) out << ',' << csvCell(name + " [" + unit + "]");
    out << '\n';
    for (std::size_t i = 0; i < records.size(); ++i) {
      const SweepPoint& p = sweep.points[i];
      const PointRecord& r = records[i];
      out << p.index << ',' << csvCell(p.folder);
      if (sweep.multi_case) out << ',' << csvCell(p.case_name);
      for (const std::string& k : sweep.swept_keys) out << ',' << csvCell(p.find(k)->written);
      out << ',' << pointStatusName(r.status) << ',' << csvCell(r.message);
      for (const auto& [name, unit] : columns.scalars) {
        out << ',';
        if (const Scalar* s = findScalar(r, name)) out << roundTrip(s->value);
      }
      out << '\n';
    }
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

// ---- HDF5

h5::Type stringType(const std::string& where) {
  h5::Type type = h5::copyType(H5T_C_S1, where);
  h5::check(H5Tset_size(type.id(), H5T_VARIABLE), where + ": cannot make a string type");
  h5::check(H5Tset_cset(type.id(), H5T_CSET_UTF8), where + ": cannot make a string type");
  return type;
}

// HDF5 strings end at a NUL; none of ours should hold one, but a message might.
std::string noNul(std::string s) {
  for (char& c : s)
    if (c == '\0') c = ' ';
  return s;
}

// A 1-D array of strings as one attribute.
void stringListAttribute(hid_t object, const std::string& name, const std::vector<std::string>& values,
                         const std::string& where) {
  const h5::Type type = stringType(where);
  const hsize_t n = values.size();
  const h5::Dataspace space = h5::simpleSpace(1, &n, nullptr, where);
  const h5::Attribute a(H5Acreate2(object, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
                        where + ": cannot create attribute '" + name + "'");
  std::vector<std::string> texts;
  std::vector<const char*> data;
  for (const std::string& v : values) texts.push_back(noNul(v));
  for (const std::string& t : texts) data.push_back(t.c_str());
  h5::check(H5Awrite(a.id(), type.id(), data.data()), where + ": cannot write attribute '" + name + "'");
}

void stringAttribute(hid_t object, const std::string& name, const std::string& value, const std::string& where) {
  const h5::Type type = stringType(where);
  const h5::Dataspace space = h5::scalarSpace(where);
  const h5::Attribute a(H5Acreate2(object, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
                        where + ": cannot create attribute '" + name + "'");
  const std::string text = noNul(value);
  const char* data = text.c_str();
  h5::check(H5Awrite(a.id(), type.id(), &data), where + ": cannot write attribute '" + name + "'");
}

h5::Group orderedGroup(hid_t loc, const std::string& name, const std::string& where) {
  const h5::PropList gcpl = h5::createPropList(H5P_GROUP_CREATE, where);
  h5::check(H5Pset_link_creation_order(gcpl.id(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
            where + ": cannot set link creation order");
  return h5::createGroup(loc, name, where, gcpl.id());
}

void numberColumn(hid_t group, const std::string& name, const std::string& unit, const std::vector<double>& values,
                  const std::string& where) {
  const std::string at = where + "/" + name;
  const hsize_t n = values.size();
  const h5::Dataspace space = h5::simpleSpace(1, &n, nullptr, at);
  const h5::Dataset d(
      H5Dcreate2(group, name.c_str(), H5T_IEEE_F64LE, space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      at + ": cannot create the dataset");
  if (n > 0)
    h5::check(H5Dwrite(d.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
              at + ": cannot write the dataset");
  stringAttribute(d.id(), "unit", unit, at);
}

void textColumn(hid_t group, const std::string& name, const std::vector<std::string>& values,
                const std::string& where) {
  const std::string at = where + "/" + name;
  const hsize_t n = values.size();
  const h5::Type type = stringType(at);
  const h5::Dataspace space = h5::simpleSpace(1, &n, nullptr, at);
  const h5::Dataset d(H5Dcreate2(group, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                      at + ": cannot create the dataset");
  std::vector<std::string> texts;
  std::vector<const char*> data;
  for (const std::string& v : values) texts.push_back(noNul(v));
  for (const std::string& t : texts) data.push_back(t.c_str());
  if (n > 0)
    h5::check(H5Dwrite(d.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
              at + ": cannot write the dataset");
}

// A swept key's value as a number in SI, where it is one.
bool numericKey(const KeySpec& k) {
  return k.kind == KeyKind::Quantity || k.kind == KeyKind::Integer || k.kind == KeyKind::Boolean;
}

double numericValue(const Case& c, const KeySpec& k) {
  const std::string_view path = k.path;
  switch (k.kind) {
    case KeyKind::Quantity:
      return c.isAuto(path) ? std::numeric_limits<double>::quiet_NaN() : c.number(path);
    case KeyKind::Integer:
      return static_cast<double>(c.integer(path));
    case KeyKind::Boolean:
      return c.flag(path) ? 1.0 : 0.0;
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

void writeH5(const fs::path& path, const Sweep& sweep, const std::vector<PointRecord>& records,
             const SummaryColumns& columns) {
  const fs::path tmp = path.string() + ".partial";
  const std::string where = tmp.string();
  try {
    h5::File file = h5::createFile(where);
    stringAttribute(file.id(), "format", kSummaryFormat, where);
    {
      const h5::Dataspace space = h5::scalarSpace(where);
      const h5::Attribute a(
          H5Acreate2(file.id(), "format_version", H5T_STD_I32LE, space.id(), H5P_DEFAULT, H5P_DEFAULT),
          where + ": cannot create attribute 'format_version'");
      const int version = kSummaryVersion;
      h5::check(H5Awrite(a.id(), H5T_NATIVE_INT, &version), where + ": cannot write attribute 'format_version'");
    }
    stringAttribute(file.id(), "sweep_name", sweep.name, where);
    stringAttribute(file.id(), "sweep_file", fs::absolute(sweep.file).lexically_normal().string(), where);
    if (sweep.multi_case) {
      std::vector<std::string> files;
      for (const fs::path& c : sweep.case_files) files.push_back(c.string());
      stringListAttribute(file.id(), "case_files", files, where);
    } else {
      stringAttribute(file.id(), "case_file", sweep.case_files.at(0).string(), where);
    }

    const std::size_t n = records.size();
    {
      const h5::Group points = orderedGroup(file.id(), "points", where);
      const std::string at = where + ":/points";
      std::vector<double> index(n), status(n);
      for (std::size_t i = 0; i < n; ++i) {
        index[i] = static_cast<double>(sweep.points[i].index);
        status[i] = static_cast<double>(static_cast<int>(records[i].status));
      }
      numberColumn(points.id(), "index", "-", index, at);
      numberColumn(points.id(), "status_code", "-", status, at);
      for (const std::string& key : sweep.swept_keys) {
        const KeySpec& spec = *findKey(key);
        if (!numericKey(spec)) continue;
        std::vector<double> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = numericValue(sweep.points[i].resolved, spec);
        numberColumn(points.id(), key, spec.kind == KeyKind::Quantity ? std::string(siUnit(spec.dimension)) : "-", v,
                     at);
      }
      for (const auto& [name, unit] : columns.scalars) {
        std::vector<double> v(n, std::numeric_limits<double>::quiet_NaN());
        for (std::size_t i = 0; i < n; ++i)
          if (const Scalar* s = findScalar(records[i], name)) v[i] = s->value;
        numberColumn(points.id(), name, unit, v, at);
      }
    }
    {
      const h5::Group text = orderedGroup(file.id(), "points_text", where);
      const std::string at = where + ":/points_text";
      std::vector<std::string> folder(n), status(n), message(n);
      for (std::size_t i = 0; i < n; ++i) {
        folder[i] = sweep.points[i].folder;
        status[i] = pointStatusName(records[i].status);
        message[i] = records[i].message;
      }
      textColumn(text.id(), "folder", folder, at);
      if (sweep.multi_case) {
        std::vector<std::string> case_name(n), case_file(n);
        for (std::size_t i = 0; i < n; ++i) {
          case_name[i] = sweep.points[i].case_name;
          case_file[i] = sweep.points[i].case_file.string();
        }
        textColumn(text.id(), "case", case_name, at);
        textColumn(text.id(), "case_file", case_file, at);
      }
      textColumn(text.id(), "status", status, at);
      textColumn(text.id(), "message", message, at);
      for (const std::string& key : sweep.swept_keys) {
        std::vector<std::string> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = sweep.points[i].find(key)->written;
        textColumn(text.id(), key, v, at);
      }
    }
    file.close(where + ": cannot close the file");
    fs::rename(tmp, path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

SweepReport finishReport(const Sweep& sweep, const fs::path& out_dir, std::vector<PointRecord> records) {
  SweepReport report;
  report.points = std::move(records);
  for (const PointRecord& r : report.points) {
    if (r.status == PointStatus::Finished) ++report.finished;
    if (r.status == PointStatus::Failed) ++report.failed;
    if (r.status == PointStatus::Missing) ++report.missing;
  }
  fs::create_directories(out_dir);
  const SummaryColumns columns = scalarColumns(report.points);
  report.csv = out_dir / "summary.csv";
  report.h5 = out_dir / "summary.h5";
  writeCsv(report.csv, sweep, report.points, columns);
  writeH5(report.h5, sweep, report.points, columns);
  return report;
}

}  // namespace

const char* pointStatusName(PointStatus s) {
  switch (s) {
    case PointStatus::Finished:
      return "finished";
    case PointStatus::Failed:
      return "failed";
    case PointStatus::Missing:
      return "missing";
  }
  return "missing";
}

fs::path pointFolder(const fs::path& out_dir, const SweepPoint& p) { return out_dir / p.folder; }
fs::path sweepSpecimenStore(const fs::path& out_dir) { return out_dir / "specimens"; }
std::string pointLabel(const Sweep& sweep, const SweepPoint& p) {
  return "point " + std::to_string(p.index + 1) + "/" + std::to_string(sweep.points.size()) + " (" + p.folder + ")";
}

fs::path sweepErrorPath(const fs::path& point_folder) { return point_folder / "sweep_error.txt"; }

PointRecord inspectPoint(const SweepPoint& p, const fs::path& folder) {
  PointRecord r;
  const fs::path result = resultPath(folder);
  std::error_code ec;
  if (isCompleteResult(result)) {
    try {
      ResultFile file = readResultFile(result);
      // runCase's resume accepts any finished result; an edited sweep or case must not pass for the old one.
      if (!isSameCase(file.meta.case_text, p.resolved)) {
        r.status = PointStatus::Failed;
        r.message = result.string() +
                    " holds a run of a different case (the sweep or its case file changed since); delete " +
                    folder.string() + " to run the point again";
        return r;
      }
      r.status = PointStatus::Finished;
      r.summary = std::move(file.summary);
    } catch (const std::exception& e) {
      r.status = PointStatus::Failed;
      r.message = e.what();
    }
    return r;
  }
  if (fs::exists(sweepErrorPath(folder), ec)) {
    r.status = PointStatus::Failed;
    r.message = readSmallFile(sweepErrorPath(folder));
    return r;
  }
  r.status = PointStatus::Missing;
  r.message = fs::exists(checkpointPath(folder), ec)
                  ? "unfinished: a checkpoint is there (killed, or still running); run the sweep or the point's "
                    "`dem run ... --resume` again to continue"
                  : "not run";
  return r;
}

std::vector<std::string> pointRunCommand(const fs::path& dem_binary, const fs::path& out_dir, const SweepPoint& p,
                                         int threads) {
  std::vector<std::string> words = {dem_binary.string(),
                                    "run",
                                    p.case_file.string(),
                                    "--out",
                                    pointFolder(out_dir, p).string(),
                                    "--resume",
                                    "--specimens",
                                    sweepSpecimenStore(out_dir).string()};
  if (threads > 0) words.insert(words.end(), {"--threads", std::to_string(threads)});
  for (const std::string& a : p.assignments()) words.insert(words.end(), {"--set", a});
  return words;
}

SweepReport runSweep(const Sweep& sweep, const SweepOptions& o) {
  if (o.out_dir.empty()) throw std::invalid_argument("runSweep: no output folder given");
  if (o.jobs < 1) throw std::invalid_argument("runSweep: jobs must be at least 1");
  if (o.jobs > 1 && o.dem_binary.empty()) throw std::invalid_argument("runSweep: jobs > 1 needs the dem binary");
  std::ostream& log = o.log ? *o.log : std::cerr;
  fs::create_directories(o.out_dir);
  log << "sweep " << sweep.name << ": " << sweep.points.size() << " points";
  if (sweep.multi_case) log << " of " << sweep.case_files.size() << " case files";
  log << " into " << o.out_dir.string() << '\n';
  std::vector<PointRecord> records;
  std::vector<std::size_t> for_jobs;  // the points left to run, with jobs > 1
  for (const SweepPoint& p : sweep.points) {
    const fs::path folder = pointFolder(o.out_dir, p);
    const std::string name = pointLabel(sweep, p);
    std::error_code ec;
    if (isCompleteResult(resultPath(folder))) {
      records.push_back(inspectPoint(p, folder));
      if (records.back().status == PointStatus::Finished)
        log << name << ": skipped (finished)\n";
      else
        log << name << ": failed: " << records.back().message << '\n';
      log.flush();
      continue;
    }
    if (o.jobs > 1) {
      for_jobs.push_back(records.size());
      records.emplace_back();  // filled in by the jobs
      continue;
    }
    const bool resuming = fs::exists(checkpointPath(folder), ec);
    log << name << (resuming ? ": resuming from its checkpoint" : ": running") << '\n';
    log.flush();
    fs::remove(sweepErrorPath(folder), ec);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      RunOptions run;
      run.out_dir = folder;
      run.threads = o.threads;
      run.resume = true;
      run.specimen_store = sweepSpecimenStore(o.out_dir);
      run.log = &log;
      run.interactive = o.interactive;
      runCase(p.resolved, run);
      records.push_back(inspectPoint(p, folder));
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      log << name << ": finished in " << std::lround(s) << " s\n";
    } catch (const RunStopped& e) {
      // A stop request ends the whole sweep; the point resumes next time.
      log << name << ": " << e.what() << '\n';
      log << "sweep " << sweep.name << ": stopped on request; run the same command again to continue\n";
      log.flush();
      throw;
    } catch (const std::exception& e) {
      PointRecord r;
      r.status = PointStatus::Failed;
      r.message = e.what();
      // Kept in the folder so --summary-only still knows why.
      std::ofstream(sweepErrorPath(folder), std::ios::trunc) << r.message << '\n';
      log << name << ": failed: " << r.message << '\n';
      records.push_back(std::move(r));
    }
    log.flush();
  }
  if (!for_jobs.empty()) runPointsAsJobs(sweep, for_jobs, o, log, records);
  SweepReport report = finishReport(sweep, o.out_dir, std::move(records));
  log << "sweep " << sweep.name << ": " << report.finished << " finished, " << report.failed << " failed; summary in "
      << report.csv.string() << " and " << report.h5.string() << '\n';
  return report;
}

SweepReport collectSweep(const Sweep& sweep, const fs::path& out_dir) {
  std::vector<PointRecord> records;
  for (const SweepPoint& p : sweep.points) records.push_back(inspectPoint(p, pointFolder(out_dir, p)));
  return finishReport(sweep, out_dir, std::move(records));
}

}  // namespace dem
