// The HDF5 results file: round trip, refusal of incomplete files, the XDMF
// side file, failures that leave nothing behind, and scripts/read_result.py.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "hdf5_handles.h"
#include "packing_file.h"
#include "results_file.h"

using namespace dem;
namespace fs = std::filesystem;

namespace {

// Each test writes in its own folder under the working directory (the build
// tree under ctest), emptied first and left behind for a look afterwards.
class ResultsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::current_path() / "results_tests_out" / info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  fs::path dir_;
};

// Values exact in binary (k / 8), so Python can rebuild and compare them.
std::vector<double> ramp(std::size_t n, double offset) {
  std::vector<double> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = offset + static_cast<double>(k) / 8.0;
  return v;
}

ParticleSnapshot makeSnapshot(std::size_t n, std::size_t m, std::uint64_t step, double time, const std::string& phase) {
  ParticleSnapshot s;
  s.step = step;
  s.time = time;
  s.phase = phase;
  s.position = ramp(3 * n, 1.0);
  s.velocity = ramp(3 * n, -2.0);
  s.angular_velocity = ramp(3 * n, 3.0);
  s.radius = ramp(n, 1e-4);
  for (std::size_t k = 0; k < n; ++k) s.id.push_back(static_cast<std::int64_t>(1000 + 7 * k));
  for (std::size_t c = 0; c < m; ++c) {
    s.contact_pairs.push_back(static_cast<std::int32_t>(c % n));
    s.contact_pairs.push_back(static_cast<std::int32_t>((c + 1) % n));
  }
  s.contact_force = ramp(3 * m, -0.5);
  return s;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::bit_cast<std::uint64_t>(a[k]) != std::bit_cast<std::uint64_t>(b[k])) return false;
  return true;
}

void expectSameSnapshot(const ParticleSnapshot& a, const ParticleSnapshot& b) {
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a.time), std::bit_cast<std::uint64_t>(b.time));
  EXPECT_EQ(a.phase, b.phase);
  EXPECT_TRUE(sameBits(a.position, b.position));
  EXPECT_TRUE(sameBits(a.velocity, b.velocity));
  EXPECT_TRUE(sameBits(a.angular_velocity, b.angular_velocity));
  EXPECT_TRUE(sameBits(a.radius, b.radius));
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.contact_pairs, b.contact_pairs);
  EXPECT_TRUE(sameBits(a.contact_force, b.contact_force));
}

struct Sample {
  ResultMetadata meta;
  std::vector<Table> tables;
  std::vector<Scalar> summary;
  std::vector<ParticleSnapshot> snapshots;
};

// Names deliberately out of alphabetical order: the file keeps the order given.
Sample makeSample() {
  Sample s;
  s.meta.attributes = {{"version", "dem 0.1.0 (abc1234)"}, {"case_name", "triaxial — loose sand"}, {"build", "-O3"}};
  s.meta.case_text = "[case]\nname = \"loose\"\n# unicode: σ3 = 100 kPa\n";
  Table shear{"shear", {{"time", "s", ramp(10, 0.0)}, {"axial_strain", "-", ramp(10, 0.5)}, {"q", "Pa", {}}}};
  // Values a text format would mangle: every bit must survive.
  shear.columns[2].values = {-0.0,
                             std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN(),
                             0.1,
                             1.0 / 3.0,
                             -1e300,
                             std::nextafter(1.0, 2.0),
                             123456.789,
                             5e-324};
  Table consolidation{"consolidation", {{"step", "-", ramp(5000, 0.0)}}};  // over one chunk
  Table empty{"empty", {{"nothing", "-", {}}}};
  s.tables = {shear, consolidation, empty};
  s.summary = {{"peak_q", "Pa", 1.5e5}, {"angle", "deg", 1.0 / 3.0}};
  s.snapshots = {makeSnapshot(5, 3, 100, 0.25, "consolidation"), makeSnapshot(4, 0, 200, 0.5, "shear")};
  return s;
}

fs::path writeSample(const fs::path& dir, const Sample& s, const std::string& name = "result.h5") {
  std::vector<fs::path> files;
  for (std::size_t k = 0; k < s.snapshots.size(); ++k) {
    files.push_back(dir / ("snap" + std::to_string(k) + ".h5"));
    writeSnapshotFile(files.back(), s.snapshots[k]);
  }
  const fs::path path = dir / name;
  writeResultFile(path, s.meta, s.tables, s.summary, files);
  return path;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

template <class F>
std::string thrownMessage(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error thrown";
  return {};
}

// Runs a shell command; returns its exit status and, in `output`, stdout and stderr.
int run(const std::string& command, std::string& output) {
  output.clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  std::size_t got;
  while ((got = fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, got);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kPython = "/usr/bin/python3";
const std::string kScripts = std::string(DEM_SOURCE_DIR) + "/scripts";

bool pythonHas(const std::string& modules) {
  std::string output;
  return run(kPython + " -c 'import " + modules + "'", output) == 0;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// A variable-length string attribute of the object at `path`.
std::string stringAttribute(hid_t file, const char* path, const char* name) {
  const h5::Attribute a(H5Aopen_by_name(file, path, name, H5P_DEFAULT, H5P_DEFAULT), std::string(path) + " " + name);
  const h5::Type type(H5Aget_type(a.id()), name);
  char* text = nullptr;
  h5::check(H5Aread(a.id(), type.id(), &text), name);
  std::string value = text;
  H5free_memory(text);
  return value;
}

}  // namespace

TEST_F(ResultsFile, RoundTripsEverythingBitForBit) {
  const Sample s = makeSample();
  const fs::path path = writeSample(dir_, s);
  ASSERT_TRUE(isCompleteResult(path));
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));

  const ResultFile r = readResultFile(path);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.meta.attributes, s.meta.attributes);
  EXPECT_EQ(r.meta.case_text, s.meta.case_text);
  ASSERT_EQ(r.tables.size(), s.tables.size());
  for (std::size_t t = 0; t < s.tables.size(); ++t) {
    EXPECT_EQ(r.tables[t].name, s.tables[t].name);
    ASSERT_EQ(r.tables[t].columns.size(), s.tables[t].columns.size());
    for (std::size_t c = 0; c < s.tables[t].columns.size(); ++c) {
      const Column& got = r.tables[t].columns[c];
      const Column& want = s.tables[t].columns[c];
      EXPECT_EQ(got.name, want.name);
      EXPECT_EQ(got.unit, want.unit);
      EXPECT_TRUE(sameBits(got.values, want.values)) << want.name;
    }
  }
  ASSERT_EQ(r.summary.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r.summary[k].name, s.summary[k].name);
    EXPECT_EQ(r.summary[k].unit, s.summary[k].unit);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(r.summary[k].value), std::bit_cast<std::uint64_t>(s.summary[k].value));
  }
  ASSERT_EQ(r.snapshot_count, 2u);
  expectSameSnapshot(readSnapshot(path, 0), s.snapshots[0]);
  expectSameSnapshot(readSnapshot(path, 1), s.snapshots[1]);
  EXPECT_NE(thrownMessage([&] { readSnapshot(path, 2); }).find("has 2 snapshots"), std::string::npos);
}

TEST_F(ResultsFile, SnapshotFilesRoundTripIncludingEmptyOnes) {
  for (const auto& [n, m] : {std::pair<std::size_t, std::size_t>{7, 9}, {3, 0}, {0, 0}}) {
    const ParticleSnapshot s = makeSnapshot(n, m, 42, 1e-3, "generate");
    const fs::path path = dir_ / ("snapshot_" + std::to_string(n) + "_" + std::to_string(m) + ".h5");
    writeSnapshotFile(path, s);
    EXPECT_FALSE(fs::exists(path.string() + ".partial"));
    expectSameSnapshot(readSnapshotFile(path), s);
  }
  // An empty snapshot also goes through a whole result.
  const fs::path empty = dir_ / "snapshot_0_0.h5";
  const fs::path path = dir_ / "result.h5";
  writeResultFile(path, {}, {}, {}, {empty});
  const ResultFile r = readResultFile(path);
  EXPECT_TRUE(r.tables.empty());
  EXPECT_TRUE(r.summary.empty());
  EXPECT_EQ(r.snapshot_count, 1u);
  expectSameSnapshot(readSnapshot(path, 0), readSnapshotFile(empty));
  // ParaView's XDMF reader fails on empty items: the snapshot has a time and no grids.
  const std::string x = readText(dir_ / "result.xmf");
  EXPECT_NE(x.find("<Time Value=\"0.001\"/>"), std::string::npos) << x;
  EXPECT_EQ(x.find("<DataItem"), std::string::npos) << x;
}

TEST_F(ResultsFile, LayoutIsTheDocumentedOne) {
  const fs::path path = writeSample(dir_, makeSample());
  const h5::File file = h5::openFile(path.string());
  for (const char* object :
       {"/case", "/series/shear/q", "/summary/peak_q", "/snapshots/00000/position", "/snapshots/00001/contact_force"})
    EXPECT_GT(H5Oexists_by_name(file.id(), object, H5P_DEFAULT), 0) << object;
  // Series are chunked, extendible and compressed.
  const h5::Dataset q = h5::openDataset(file.id(), "/series/shear/q", "test");
  const h5::PropList dcpl(H5Dget_create_plist(q.id()), "test");
  EXPECT_EQ(H5Pget_layout(dcpl.id()), H5D_CHUNKED);
  EXPECT_EQ(H5Pget_nfilters(dcpl.id()), 2);
  const h5::Dataspace space(H5Dget_space(q.id()), "test");
  hsize_t dims = 0, max_dims = 0;
  H5Sget_simple_extent_dims(space.id(), &dims, &max_dims);
  EXPECT_EQ(dims, 10u);
  EXPECT_EQ(max_dims, H5S_UNLIMITED);

  EXPECT_EQ(stringAttribute(file.id(), "/", "format"), "dem-result");
  EXPECT_EQ(stringAttribute(file.id(), "/series/shear/q", "unit"), "Pa");
  EXPECT_EQ(stringAttribute(file.id(), "/summary/angle", "unit"), "deg");
  EXPECT_EQ(stringAttribute(file.id(), "/snapshots/00001", "phase"), "shear");
  EXPECT_EQ(stringAttribute(file.id(), "/snapshots/00001", "time_unit"), "s");
  const std::pair<const char*, const char*> units[] = {
      {"position", "m"}, {"velocity", "m/s"},    {"angular_velocity", "rad/s"}, {"radius", "m"},
      {"id", "-"},       {"contact_pairs", "-"}, {"contact_force", "N"}};
  for (const auto& [name, unit] : units)
    EXPECT_EQ(stringAttribute(file.id(), (std::string("/snapshots/00000/") + name).c_str(), "unit"), unit) << name;
}

TEST_F(ResultsFile, MissingSnapshotFileLeavesNothingBehind) {
  Sample s = makeSample();
  std::vector<fs::path> files{dir_ / "snap0.h5", dir_ / "never_written.h5"};
  writeSnapshotFile(files[0], s.snapshots[0]);
  const fs::path path = dir_ / "result.h5";
  const std::string message = thrownMessage([&] { writeResultFile(path, s.meta, s.tables, s.summary, files); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("never_written.h5"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));
  EXPECT_FALSE(fs::exists(dir_ / "result.xmf"));
  EXPECT_FALSE(isCompleteResult(path));
}

TEST_F(ResultsFile, BadInputIsRefusedBeforeAnythingIsWritten) {
  const fs::path path = dir_ / "result.h5";
  Table ragged{"shear", {{"a", "-", {1, 2, 3}}, {"b", "-", {1, 2}}}};
  EXPECT_NE(thrownMessage([&] { writeResultFile(path, {}, {ragged}, {}, {}); }).find("column 'b' has 2 rows"),
            std::string::npos);
  ResultMetadata reserved;
  reserved.attributes = {{"complete", "1"}};
  EXPECT_NE(thrownMessage([&] { writeResultFile(path, reserved, {}, {}, {}); }).find("reserved"), std::string::npos);
  EXPECT_NE(thrownMessage([&] { writeResultFile(path, {}, {{"a/b", {}}}, {}, {}); }).find("'a/b'"), std::string::npos);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));

  ParticleSnapshot bad = makeSnapshot(3, 2, 0, 0.0, "x");
  bad.contact_pairs[1] = 3;  // only particles 0..2
  const fs::path snap = dir_ / "snap.h5";
  EXPECT_NE(thrownMessage([&] { writeSnapshotFile(snap, bad); }).find(snap.string()), std::string::npos);
  bad = makeSnapshot(3, 2, 0, 0.0, "x");
  bad.velocity.pop_back();
  EXPECT_NE(thrownMessage([&] { writeSnapshotFile(snap, bad); }).find("velocity"), std::string::npos);
  EXPECT_FALSE(fs::exists(snap));
  EXPECT_FALSE(fs::exists(snap.string() + ".partial"));
}

// A failure after the partial file is written (here its rename, onto a
// folder of the snapshot's name) removes the partial file and names both.
TEST_F(ResultsFile, ASnapshotThatCannotTakeItsNameLeavesNoPartialFile) {
  const fs::path snap = dir_ / "snap.h5";
  fs::create_directory(snap);
  const std::string message = thrownMessage([&] { writeSnapshotFile(snap, makeSnapshot(3, 2, 0, 0.0, "x")); });
  EXPECT_NE(message.find("cannot rename '" + snap.string() + ".partial'"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(snap.string() + ".partial"));
  EXPECT_TRUE(fs::is_directory(snap));
}

TEST_F(ResultsFile, FileWithoutCompleteIsRefused) {
  const fs::path path = writeSample(dir_, makeSample());
  {  // What a writer killed before its last attribute leaves.
    const h5::File file = h5::openFile(path.string(), H5F_ACC_RDWR);
    ASSERT_GE(H5Adelete(file.id(), "complete"), 0);
  }
  EXPECT_FALSE(isCompleteResult(path));
  const std::string message = thrownMessage([&] { readResultFile(path); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("incomplete"), std::string::npos) << message;
  EXPECT_NE(thrownMessage([&] { readSnapshot(path, 0); }).find("incomplete"), std::string::npos);
}

TEST_F(ResultsFile, TruncatedFileIsRefused) {
  const fs::path path = writeSample(dir_, makeSample());
  fs::resize_file(path, fs::file_size(path) / 2);
  EXPECT_FALSE(isCompleteResult(path));
  EXPECT_NE(thrownMessage([&] { readResultFile(path); }).find(path.string()), std::string::npos);
}

TEST_F(ResultsFile, OtherFilesAreRefused) {
  const fs::path text = dir_ / "notes.h5";
  std::ofstream(text) << "not hdf5\n";
  EXPECT_FALSE(isCompleteResult(text));
  EXPECT_NE(thrownMessage([&] { readResultFile(text); }).find("cannot open as an HDF5 file"), std::string::npos);
  EXPECT_FALSE(isCompleteResult(dir_ / "missing.h5"));

  // A snapshot file is HDF5 too, but not a result.
  const fs::path snap = dir_ / "snap.h5";
  writeSnapshotFile(snap, makeSnapshot(2, 1, 0, 0.0, "x"));
  EXPECT_FALSE(isCompleteResult(snap));
  EXPECT_NE(thrownMessage([&] { readResultFile(snap); }).find("'dem-snapshot' file, not a 'dem-result' file"),
            std::string::npos);
  EXPECT_NE(thrownMessage([&] { writeResultFile(dir_ / "r.h5", {}, {}, {}, {text}); }).find("notes.h5"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "r.h5"));
}

TEST_F(ResultsFile, XdmfNamesTheDatasetsAndCounts) {
  const fs::path path = writeSample(dir_, makeSample());
  const fs::path xmf = dir_ / "result.xmf";
  ASSERT_TRUE(fs::exists(xmf));
  EXPECT_FALSE(fs::exists(dir_ / "result.xmf.partial"));
  const std::string x = readText(xmf);
  for (const char* needle :
       {"<Xdmf Version=\"3.0\"", "CollectionType=\"Temporal\"", "CollectionType=\"Spatial\"", "<Time Value=\"0.25\"/>",
        "<Time Value=\"0.5\"/>", "TopologyType=\"Polyvertex\" NumberOfElements=\"5\"",
        "TopologyType=\"Polyline\" NumberOfElements=\"3\" NodesPerElement=\"2\"",
        "TopologyType=\"Polyline\" NumberOfElements=\"0\"",
        "Dimensions=\"5 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">result.h5:/snapshots/00000/position<",
        ">result.h5:/snapshots/00000/contact_pairs<", ">result.h5:/snapshots/00001/radius<",
        ">result.h5:/snapshots/00001/id<", "Name=\"force\" AttributeType=\"Vector\" Center=\"Cell\""})
    EXPECT_NE(x.find(needle), std::string::npos) << needle;

  // It parses as XML and every HDF reference names a dataset that exists.
  std::string output;
  if (run(kPython + " -c 'import xml.etree.ElementTree'", output) != 0) GTEST_SKIP() << "no " << kPython;
  const std::string check =
      "import sys, xml.etree.ElementTree as ET\n"
      "items = [i.text.strip() for i in ET.parse(sys.argv[1]).iter('DataItem')]\n"
      "print(len(items))\n"
      "print('\\n'.join(sorted(set(items))))\n";
  ASSERT_EQ(run(kPython + " -c \"" + check + "\" " + quoted(xmf), output), 0) << output;
  std::istringstream lines(output);
  int items = 0;
  lines >> items;
  // 5 items for the particles, 3 for the contacts, 1 (their geometry) without contacts.
  EXPECT_EQ(items, 5 + 3 + 5 + 1);
  const h5::File file = h5::openFile(path.string());
  std::string ref;
  while (lines >> ref) {
    ASSERT_EQ(ref.rfind("result.h5:", 0), 0u) << ref;
    EXPECT_GT(H5Oexists_by_name(file.id(), ref.substr(10).c_str(), H5P_DEFAULT), 0) << ref;
  }
}

TEST_F(ResultsFile, MissingFolderThrowsNamingThePath) {
  const fs::path path = dir_ / "no_such_folder" / "result.h5";
  std::string message = thrownMessage([&] { writeResultFile(path, {}, {}, {}, {}); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("does not exist"), std::string::npos) << message;
  message = thrownMessage([&] { writeSnapshotFile(path, {}); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path.parent_path()));
}

TEST_F(ResultsFile, FolderThatIsAFileThrowsNamingThePath) {
  std::ofstream(dir_ / "plain") << "x";
  const fs::path path = dir_ / "plain" / "result.h5";
  EXPECT_NE(thrownMessage([&] { writeResultFile(path, {}, {}, {}, {}); }).find(path.string()), std::string::npos);
  EXPECT_NE(thrownMessage([&] { writeSnapshotFile(path, {}); }).find(path.string()), std::string::npos);
}

TEST_F(ResultsFile, UnwritableFolderThrowsNamingThePath) {
  const fs::path locked = dir_ / "locked";
  fs::create_directory(locked);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  const bool writable = access(locked.c_str(), W_OK) == 0;  // root writes anyway
  const fs::path path = locked / "result.h5";
  std::string message;
  if (!writable) message = thrownMessage([&] { writeResultFile(path, {}, {}, {}, {}); });
  fs::permissions(locked, fs::perms::owner_all);
  if (writable) GTEST_SKIP() << "running as root: permissions are not enforced";
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(ResultsFile, PythonReaderPrintsAndLoadsTheResult) {
  if (!pythonHas("h5py, numpy")) GTEST_SKIP() << kPython << " has no h5py or numpy";
  const fs::path path = writeSample(dir_, makeSample());
  std::string output;
  ASSERT_EQ(run(kPython + " " + kScripts + "/read_result.py " + quoted(path), output), 0) << output;
  for (const char* needle : {"case_name = triaxial — loose sand", "peak_q = 150000 Pa", "shear: 10 rows",
                             "axial_strain [-]", "q [Pa]", "consolidation: 5000 rows", "snapshots: 2"})
    EXPECT_NE(output.find(needle), std::string::npos) << needle << "\n" << output;

  // load() and load_snapshot() give the same numbers (k / 8 is exact in both languages).
  const std::string check =
      "import sys, numpy as np\n"
      "sys.path.insert(0, sys.argv[1])\n"
      "import read_result as rr\n"
      "r = rr.load(sys.argv[2])\n"
      "assert list(r['series']) == ['shear', 'consolidation', 'empty'], list(r['series'])\n"
      "assert np.array_equal(r['series']['shear']['axial_strain'], 0.5 + np.arange(10) / 8.0)\n"
      "assert r['units']['shear']['q'] == 'Pa'\n"
      "assert r['series']['empty']['nothing'].shape == (0,)\n"
      "assert r['summary']['angle'] == 1.0 / 3.0 and r['summary_units']['angle'] == 'deg'\n"
      "assert list(r['meta']) == ['version', 'case_name', 'build'], list(r['meta'])\n"
      "assert r['case'].startswith('[case]') and r['snapshot_count'] == 2\n"
      "s = rr.load_snapshot(sys.argv[2], 1)\n"
      "assert s['position'].shape == (4, 3) and s['contact_pairs'].shape == (0, 2)\n"
      "assert np.array_equal(s['radius'], 1e-4 + np.arange(4) / 8.0)\n"
      "assert s['step'] == 200 and s['time'] == 0.5 and s['phase'] == 'shear'\n"
      "print('ok')\n";
  ASSERT_EQ(run(kPython + " -c \"" + check + "\" " + kScripts + " " + quoted(path), output), 0) << output;
  EXPECT_EQ(output, "ok\n");
}

TEST_F(ResultsFile, PythonReaderRefusesAnIncompleteFile) {
  if (!pythonHas("h5py, numpy")) GTEST_SKIP() << kPython << " has no h5py or numpy";
  const fs::path path = writeSample(dir_, makeSample());
  {
    const h5::File file = h5::openFile(path.string(), H5F_ACC_RDWR);
    ASSERT_GE(H5Adelete(file.id(), "complete"), 0);
  }
  std::string output;
  EXPECT_NE(run(kPython + " " + kScripts + "/read_result.py " + quoted(path), output), 0);
  EXPECT_NE(output.find("incomplete"), std::string::npos) << output;
  EXPECT_EQ(output.find("Traceback"), std::string::npos) << output;
}

// scripts/export-specimen turns a preparation's snapshot into a packing the
// benchmarks read: the same spheres, and a box of the lateral wall's radius
// (given, or the outermost sphere's reach) from the lowest sphere bottom to
// the highest top.
ParticleSnapshot specimenSnapshot() {
  ParticleSnapshot s = makeSnapshot(4, 0, 100, 0.25, "consolidation");
  s.position = {0.0, 0.0, 2e-4, 6e-4, 0.0, 4e-4, -2e-4, 3e-4, 9e-4, 1e-4, -5e-4, 1.2e-3};
  s.radius = {1.5e-4, 2e-4, 1e-4, 1.25e-4};
  return s;
}

TEST_F(ResultsFile, ExportSpecimenWritesThePackingTheBenchmarksRead) {
  if (!pythonHas("h5py, numpy")) GTEST_SKIP() << kPython << " has no h5py or numpy";
  const ParticleSnapshot s = specimenSnapshot();
  const fs::path snapshot = dir_ / "snap_00001.h5", given = dir_ / "given.txt", reach = dir_ / "reach.txt";
  writeSnapshotFile(snapshot, s);
  std::string output;
  ASSERT_EQ(run(kPython + " " + kScripts + "/export-specimen " + quoted(snapshot) + " " + quoted(given) +
                    " --radius 1e-3 --note 'a test specimen'",
                output),
            0)
      << output;
  ASSERT_EQ(run(kPython + " " + kScripts + "/export-specimen " + quoted(snapshot) + " " + quoted(reach), output), 0)
      << output;
  const Packing with_radius = readPackingFile(given.string()), by_reach = readPackingFile(reach.string());
  ASSERT_EQ(with_radius.spheres.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(with_radius.spheres[k].centre[c], s.position[3 * k + static_cast<std::size_t>(c)], 1e-15) << k;
    EXPECT_NEAR(with_radius.spheres[k].radius, s.radius[k], 1e-15) << k;
  }
  // Lowest bottom: sphere 0 (2e-4 - 1.5e-4); highest top: sphere 3 (1.2e-3 + 1.25e-4); outermost
  // reach: sphere 1 (6e-4 + 2e-4).
  EXPECT_NEAR(with_radius.box.lo.x(), -1e-3, 1e-15);
  EXPECT_NEAR(with_radius.box.hi.y(), 1e-3, 1e-15);
  EXPECT_NEAR(with_radius.box.lo.z(), 5e-5, 1e-15);
  EXPECT_NEAR(with_radius.box.hi.z(), 1.325e-3, 1e-15);
  EXPECT_NEAR(by_reach.box.hi.x(), 8e-4, 1e-15);
  EXPECT_NEAR(by_reach.box.lo.y(), -8e-4, 1e-15);
}

TEST_F(ResultsFile, ExportSpecimenRefusesBadInputAndWritesNothing) {
  if (!pythonHas("h5py, numpy")) GTEST_SKIP() << kPython << " has no h5py or numpy";
  const fs::path folder = dir_ / "export";
  fs::create_directory(folder);
  const fs::path snapshot = dir_ / "snap_00001.h5", out = folder / "out.txt";
  writeSnapshotFile(snapshot, specimenSnapshot());
  const auto refused = [&](const std::string& arguments, const std::string& why) {
    std::string output;
    EXPECT_NE(run(kPython + " " + kScripts + "/export-specimen " + arguments, output), 0) << arguments;
    EXPECT_NE(output.find(why), std::string::npos) << output;
    EXPECT_EQ(output.find("Traceback"), std::string::npos) << output;
    EXPECT_TRUE(fs::is_empty(folder)) << arguments << ": something was written";
  };
  refused(quoted(snapshot) + " " + quoted(out) + " --radius 5e-4", "reach beyond --radius");
  refused(quoted(snapshot) + " " + quoted(out) + " --radius -1", "--radius must be a positive length");
  refused(quoted(dir_ / "missing.h5") + " " + quoted(out), "cannot read");
  refused(quoted(snapshot) + " " + quoted(folder / "no" / "out.txt"), "cannot write");
  {
    const h5::File file = h5::openFile(snapshot.string(), H5F_ACC_RDWR);
    ASSERT_GE(H5Adelete(file.id(), "complete"), 0);
  }
  refused(quoted(snapshot) + " " + quoted(out), "incomplete");
}
