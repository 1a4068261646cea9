#include "results_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include "hdf5_handles.h"

namespace dem {
namespace {

namespace fs = std::filesystem;

constexpr char kResultFormat[] = "dem-result";
constexpr char kSnapshotFormat[] = "dem-snapshot";
constexpr int kFormatVersion = 1;
constexpr char kSnapshotGroup[] = "snapshot";  // inside a snapshot file
constexpr hsize_t kChunkRows = 4096;
constexpr unsigned kDeflateLevel = 4;
constexpr std::size_t kMaxSnapshots = 100000;  // five-digit group names keep name order = time order

bool isReserved(const std::string& name) { return name == "format" || name == "format_version" || name == "complete"; }

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw std::runtime_error(where + ": " + what);
}

// Names become HDF5 link names: '/' would make a path and '.' is the group itself.
void checkName(const std::string& name, const std::string& what, const std::string& where) {
  if (name.empty() || name == "." || name.find_first_of(std::string("/\0", 2)) != std::string::npos)
    fail(where, what + " name '" + name + "' is empty or holds '/', not usable as an HDF5 name");
}

std::string snapshotName(std::size_t k) {
  std::string name = std::to_string(k);
  return std::string(name.size() < 5 ? 5 - name.size() : 0, '0') + name;
}

// The folder must exist: a mistyped output folder fails here, not after the run.
void checkFolder(const fs::path& path) {
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    fail(path.string(), "folder '" + folder.string() + "' does not exist or is not a folder");
}

// Shortest text that reads back as the same double.
std::string roundTrip(double x) {
  std::array<char, 32> buffer;
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), x);
  return std::string(buffer.data(), end);
}

// ---- attributes and strings

h5::Type stringType(const std::string& where) {
  h5::Type type = h5::copyType(H5T_C_S1, where);
  h5::check(H5Tset_size(type.id(), H5T_VARIABLE), where + ": cannot make a string type");
  h5::check(H5Tset_cset(type.id(), H5T_CSET_UTF8), where + ": cannot make a string type");
  return type;
}

void checkNoNul(const std::string& value, const std::string& what, const std::string& where) {
  if (value.find('\0') != std::string::npos)
    fail(where, what + " holds a NUL character, which HDF5 strings cannot carry");
}

void writeStringAttribute(hid_t object, const std::string& name, const std::string& value, const std::string& where) {
  checkNoNul(value, "attribute '" + name + "'", where);
  const h5::Type type = stringType(where);
  const h5::Dataspace space = h5::scalarSpace(where);
  const h5::Attribute attribute(H5Acreate2(object, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
                                where + ": cannot create attribute '" + name + "'");
  const char* text = value.c_str();
  h5::check(H5Awrite(attribute.id(), type.id(), &text), where + ": cannot write attribute '" + name + "'");
}

template <class T>
void writeNumberAttribute(hid_t object, const std::string& name, hid_t file_type, hid_t memory_type, T value,
                          const std::string& where) {
  const h5::Dataspace space = h5::scalarSpace(where);
  const h5::Attribute attribute(H5Acreate2(object, name.c_str(), file_type, space.id(), H5P_DEFAULT, H5P_DEFAULT),
                                where + ": cannot create attribute '" + name + "'");
  h5::check(H5Awrite(attribute.id(), memory_type, &value), where + ": cannot write attribute '" + name + "'");
}

// One string from an attribute or a dataset, variable-length or fixed-length
// (the latter so files touched by other tools still read).
template <class Read>
std::string readStringValue(hid_t file_type, hid_t space, Read read, const std::string& where) {
  if (H5Tget_class(file_type) != H5T_STRING) fail(where, "is not a string");
  if (H5Sget_simple_extent_npoints(space) != 1) fail(where, "is not a single string");
  const h5::Type memory = h5::copyType(file_type, where);
  const htri_t variable = H5Tis_variable_str(file_type);
  if (variable < 0) h5::fail(where + ": cannot read the string type");
  if (variable > 0) {
    char* text = nullptr;
    h5::check(read(memory.id(), &text), where + ": cannot read the string");
    std::string value = text != nullptr ? text : "";
    H5free_memory(text);
    return value;
  }
  std::string value(H5Tget_size(file_type), '\0');
  h5::check(read(memory.id(), value.data()), where + ": cannot read the string");
  value.resize(std::min(value.size(), value.find('\0')));
  if (H5Tget_strpad(file_type) == H5T_STR_SPACEPAD) value.erase(value.find_last_not_of(' ') + 1);
  return value;
}

std::string readStringAttribute(hid_t object, const std::string& name, const std::string& where) {
  const std::string at = where + " attribute '" + name + "'";
  const h5::Attribute attribute = h5::openAttribute(object, name, where);
  const h5::Type type(H5Aget_type(attribute.id()), at + ": cannot read its type");
  const h5::Dataspace space(H5Aget_space(attribute.id()), at + ": cannot read its shape");
  return readStringValue(
      type.id(), space.id(), [&](hid_t memory, void* buffer) { return H5Aread(attribute.id(), memory, buffer); }, at);
}

template <class T>
T readNumberAttribute(hid_t object, const std::string& name, hid_t memory_type, const std::string& where) {
  const std::string at = where + " attribute '" + name + "'";
  const h5::Attribute attribute = h5::openAttribute(object, name, where);
  const h5::Type type(H5Aget_type(attribute.id()), at + ": cannot read its type");
  const h5::Dataspace space(H5Aget_space(attribute.id()), at + ": cannot read its shape");
  const H5T_class_t cls = H5Tget_class(type.id());
  if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || H5Sget_simple_extent_npoints(space.id()) != 1)
    fail(at, "is not a single number");
  T value{};
  h5::check(H5Aread(attribute.id(), memory_type, &value), at + ": cannot read it");
  return value;
}

bool isStringAttribute(hid_t object, const std::string& name, const std::string& where) {
  const h5::Attribute attribute = h5::openAttribute(object, name, where);
  const h5::Type type(H5Aget_type(attribute.id()), where + " attribute '" + name + "': cannot read its type");
  return H5Tget_class(type.id()) == H5T_STRING;
}

bool hasAttribute(hid_t object, const std::string& name, const std::string& where) {
  const htri_t exists = H5Aexists(object, name.c_str());
  if (exists < 0) h5::fail(where + ": cannot look for attribute '" + name + "'");
  return exists > 0;
}

// Attribute names in creation order where it is tracked, else in name order.
std::vector<std::string> attributeNames(hid_t object, const std::string& where) {
  std::vector<std::string> names;
  const H5A_operator2_t collect = [](hid_t, const char* name, const H5A_info_t*, void* data) -> herr_t {
    try {
      static_cast<std::vector<std::string>*>(data)->emplace_back(name);
      return 0;
    } catch (...) {
      return -1;
    }
  };
  if (H5Aiterate2(object, H5_INDEX_CRT_ORDER, H5_ITER_INC, nullptr, collect, &names) >= 0) return names;
  names.clear();
  h5::check(H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names),
            where + ": cannot list the attributes");
  return names;
}

// Link names in creation order where it is tracked, else in name order.
std::vector<std::string> linkNames(hid_t group, const std::string& where) {
  H5G_info_t info;
  h5::check(H5Gget_info(group, &info), where + ": cannot list the group");
  const h5::PropList gcpl(H5Gget_create_plist(group), where + ": cannot read the group's properties");
  unsigned order = 0;
  h5::check(H5Pget_link_creation_order(gcpl.id(), &order), where + ": cannot read the group's properties");
  const H5_index_t index = (order & H5P_CRT_ORDER_TRACKED) != 0 ? H5_INDEX_CRT_ORDER : H5_INDEX_NAME;
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t size = H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (size < 0) h5::fail(where + ": cannot list the group");
    std::string name(static_cast<std::size_t>(size) + 1, '\0');
    if (H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, k, name.data(), name.size(), H5P_DEFAULT) < 0)
      h5::fail(where + ": cannot list the group");
    name.resize(static_cast<std::size_t>(size));
    names.push_back(std::move(name));
  }
  return names;
}

// A group that remembers the order its members were made in.
h5::Group createOrderedGroup(hid_t loc, const std::string& name, const std::string& where) {
  const h5::PropList gcpl = h5::createPropList(H5P_GROUP_CREATE, where);
  h5::check(H5Pset_link_creation_order(gcpl.id(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
            where + ": cannot set link creation order");
  return h5::createGroup(loc, name, where, gcpl.id());
}

// ---- arrays

// A [rows] (cols == 0) or [rows, cols] dataset, chunked, shuffled and deflated,
// extendible along the rows: series can grow, and n = 0 still has a legal chunk.
template <class T>
void writeArray(hid_t loc, const std::string& name, hid_t file_type, hid_t memory_type, const std::vector<T>& values,
                hsize_t cols, hsize_t chunk_rows, const std::string& unit, const std::string& where) {
  const std::string at = where + "/" + name;
  const int rank = cols == 0 ? 1 : 2;
  const hsize_t rows = values.size() / std::max<hsize_t>(cols, 1);
  const hsize_t dims[2] = {rows, cols};
  const hsize_t max_dims[2] = {H5S_UNLIMITED, cols};
  const hsize_t chunk[2] = {chunk_rows, cols};
  const h5::Dataspace space = h5::simpleSpace(rank, dims, max_dims, at);
  const h5::PropList dcpl = h5::createPropList(H5P_DATASET_CREATE, at);
  h5::check(H5Pset_chunk(dcpl.id(), rank, chunk), at + ": cannot set chunking");
  h5::check(H5Pset_shuffle(dcpl.id()), at + ": cannot set the shuffle filter");
  h5::check(H5Pset_deflate(dcpl.id(), kDeflateLevel), at + ": cannot set deflate");
  const h5::Dataset dataset(H5Dcreate2(loc, name.c_str(), file_type, space.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT),
                            at + ": cannot create the dataset");
  if (!values.empty())
    h5::check(H5Dwrite(dataset.id(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
              at + ": cannot write the dataset");
  writeStringAttribute(dataset.id(), "unit", unit, at);
}

// The rows of a [rows] (cols == 0) or [rows, cols] dataset of class `cls`;
// anything else is not what this format writes, so it is refused.
hsize_t datasetRows(hid_t dataset, H5T_class_t cls, hsize_t cols, const std::string& at) {
  const h5::Type type(H5Dget_type(dataset), at + ": cannot read its type");
  if (H5Tget_class(type.id()) != cls) fail(at, cls == H5T_FLOAT ? "is not floating-point" : "is not integer");
  const h5::Dataspace space(H5Dget_space(dataset), at + ": cannot read its shape");
  const int rank = H5Sget_simple_extent_ndims(space.id());
  hsize_t dims[2] = {0, 0};
  if (rank != (cols == 0 ? 1 : 2) || H5Sget_simple_extent_dims(space.id(), dims, nullptr) < 0 ||
      (cols != 0 && dims[1] != cols))
    fail(at, "has the wrong shape, expected " + std::string(cols == 0 ? "[n]" : "[n, " + std::to_string(cols) + "]"));
  return dims[0];
}

hsize_t datasetRows(hid_t loc, const std::string& name, H5T_class_t cls, hsize_t cols, const std::string& where) {
  const h5::Dataset dataset = h5::openDataset(loc, name, where);
  return datasetRows(dataset.id(), cls, cols, where + "/" + name);
}

template <class T>
std::vector<T> readArray(hid_t loc, const std::string& name, hid_t memory_type, H5T_class_t cls, hsize_t cols,
                         const std::string& where, std::string* unit = nullptr) {
  const std::string at = where + "/" + name;
  const h5::Dataset dataset = h5::openDataset(loc, name, where);
  const hsize_t rows = datasetRows(dataset.id(), cls, cols, at);
  std::vector<T> values(rows * std::max<hsize_t>(cols, 1));
  if (!values.empty())
    h5::check(H5Dread(dataset.id(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
              at + ": cannot read the dataset");
  if (unit != nullptr) *unit = readStringAttribute(dataset.id(), "unit", at);
  return values;
}

void writeStringDataset(hid_t loc, const std::string& name, const std::string& value, const std::string& where) {
  const std::string at = where + "/" + name;
  checkNoNul(value, "the text", at);
  const h5::Type type = stringType(at);
  const h5::Dataspace space = h5::scalarSpace(at);
  const h5::Dataset dataset(H5Dcreate2(loc, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            at + ": cannot create the dataset");
  const char* text = value.c_str();
  h5::check(H5Dwrite(dataset.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text), at + ": cannot write the text");
}

std::string readStringDataset(hid_t loc, const std::string& name, const std::string& where) {
  const std::string at = where + "/" + name;
  const h5::Dataset dataset = h5::openDataset(loc, name, where);
  const h5::Type type(H5Dget_type(dataset.id()), at + ": cannot read its type");
  const h5::Dataspace space(H5Dget_space(dataset.id()), at + ": cannot read its shape");
  return readStringValue(
      type.id(), space.id(),
      [&](hid_t memory, void* buffer) { return H5Dread(dataset.id(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer); },
      at);
}

// ---- format check

void writeFormatAttributes(hid_t file, const char* format, const std::string& where) {
  writeStringAttribute(file, "format", format, where);
  writeNumberAttribute(file, "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, std::int32_t{kFormatVersion}, where);
}

// Written last: its presence says every byte before it reached the file.
void writeCompleteAttribute(hid_t file, const std::string& where) {
  writeNumberAttribute(file, "complete", H5T_STD_I32LE, H5T_NATIVE_INT32, std::int32_t{1}, where);
}

void checkFormat(hid_t file, const std::string& format, const std::string& where) {
  if (!hasAttribute(file, "format", where)) fail(where, "not a " + format + " file (no format attribute)");
  const std::string found = readStringAttribute(file, "format", where);
  if (found != format) fail(where, "is a '" + found + "' file, not a '" + format + "' file");
  const auto version = readNumberAttribute<std::int64_t>(file, "format_version", H5T_NATIVE_INT64, where);
  if (version != kFormatVersion)
    fail(where, format + " format_version " + std::to_string(version) + ", this build reads version " +
                    std::to_string(kFormatVersion));
  if (!hasAttribute(file, "complete", where) ||
      readNumberAttribute<std::int64_t>(file, "complete", H5T_NATIVE_INT64, where) != 1)
    fail(where, "incomplete " + format + " file (no complete = 1): its writer was killed or failed before the end");
}

// ---- snapshots

struct SnapshotShape {
  std::uint64_t step = 0;
  double time = 0.0;
  hsize_t particles = 0;
  hsize_t contacts = 0;
};

void checkSnapshot(const ParticleSnapshot& s, const std::string& where) {
  checkNoNul(s.phase, "the phase", where);
  const std::size_t n = s.radius.size();
  const auto need = [&](const std::vector<double>& v, const char* name) {
    if (v.size() != 3 * n)
      fail(where, std::string(name) + " has " + std::to_string(v.size()) + " values, need 3 per particle (" +
                      std::to_string(n) + " radii)");
  };
  need(s.position, "position");
  need(s.velocity, "velocity");
  need(s.angular_velocity, "angular_velocity");
  if (s.id.size() != n)
    fail(where, "id has " + std::to_string(s.id.size()) + " values for " + std::to_string(n) + " radii");
  if (s.contact_pairs.size() % 2 != 0) fail(where, "contact_pairs has an odd number of indices");
  const std::size_t m = s.contact_pairs.size() / 2;
  if (s.contact_force.size() != 3 * m)
    fail(where, "contact_force has " + std::to_string(s.contact_force.size()) + " values, need 3 per contact (" +
                    std::to_string(m) + " pairs)");
  for (const std::int32_t i : s.contact_pairs)
    if (i < 0 || static_cast<std::size_t>(i) >= n)
      fail(where, "contact_pairs index " + std::to_string(i) + " is outside 0.." + std::to_string(n) + " particles");
}

hsize_t chunkRows(std::size_t rows) { return std::clamp<hsize_t>(rows, 1, kChunkRows); }

void writeSnapshotGroup(hid_t group, const ParticleSnapshot& s, const std::string& where) {
  writeNumberAttribute(group, "step", H5T_STD_U64LE, H5T_NATIVE_UINT64, std::uint64_t{s.step}, where);
  writeNumberAttribute(group, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s.time, where);
  writeStringAttribute(group, "time_unit", "s", where);
  writeStringAttribute(group, "phase", s.phase, where);
  const hsize_t n = chunkRows(s.radius.size());
  const hsize_t m = chunkRows(s.contact_pairs.size() / 2);
  const hid_t f64 = H5T_IEEE_F64LE, d = H5T_NATIVE_DOUBLE;
  writeArray(group, "position", f64, d, s.position, 3, n, "m", where);
  writeArray(group, "velocity", f64, d, s.velocity, 3, n, "m/s", where);
  writeArray(group, "angular_velocity", f64, d, s.angular_velocity, 3, n, "rad/s", where);
  writeArray(group, "radius", f64, d, s.radius, 0, n, "m", where);
  writeArray(group, "id", H5T_STD_I64LE, H5T_NATIVE_INT64, s.id, 0, n, "-", where);
  writeArray(group, "contact_pairs", H5T_STD_I32LE, H5T_NATIVE_INT32, s.contact_pairs, 2, m, "-", where);
  writeArray(group, "contact_force", f64, d, s.contact_force, 3, m, "N", where);
}

// Checks a snapshot group holds every dataset with consistent shapes, without
// reading the arrays: done on each snapshot file before it is copied in.
SnapshotShape inspectSnapshotGroup(hid_t group, const std::string& where) {
  SnapshotShape shape;
  shape.step = readNumberAttribute<std::uint64_t>(group, "step", H5T_NATIVE_UINT64, where);
  shape.time = readNumberAttribute<double>(group, "time", H5T_NATIVE_DOUBLE, where);
  readStringAttribute(group, "phase", where);
  shape.particles = datasetRows(group, "position", H5T_FLOAT, 3, where);
  shape.contacts = datasetRows(group, "contact_pairs", H5T_INTEGER, 2, where);
  const auto same = [&](const char* name, H5T_class_t cls, hsize_t cols, hsize_t expected) {
    const hsize_t rows = datasetRows(group, name, cls, cols, where);
    if (rows != expected)
      fail(where + "/" + name, "has " + std::to_string(rows) + " rows, expected " + std::to_string(expected));
  };
  same("velocity", H5T_FLOAT, 3, shape.particles);
  same("angular_velocity", H5T_FLOAT, 3, shape.particles);
  same("radius", H5T_FLOAT, 0, shape.particles);
  same("id", H5T_INTEGER, 0, shape.particles);
  same("contact_force", H5T_FLOAT, 3, shape.contacts);
  return shape;
}

ParticleSnapshot readSnapshotGroup(hid_t group, const std::string& where) {
  const SnapshotShape shape = inspectSnapshotGroup(group, where);
  ParticleSnapshot s;
  s.step = shape.step;
  s.time = shape.time;
  s.phase = readStringAttribute(group, "phase", where);
  const hid_t d = H5T_NATIVE_DOUBLE;
  s.position = readArray<double>(group, "position", d, H5T_FLOAT, 3, where);
  s.velocity = readArray<double>(group, "velocity", d, H5T_FLOAT, 3, where);
  s.angular_velocity = readArray<double>(group, "angular_velocity", d, H5T_FLOAT, 3, where);
  s.radius = readArray<double>(group, "radius", d, H5T_FLOAT, 0, where);
  s.id = readArray<std::int64_t>(group, "id", H5T_NATIVE_INT64, H5T_INTEGER, 0, where);
  s.contact_pairs = readArray<std::int32_t>(group, "contact_pairs", H5T_NATIVE_INT32, H5T_INTEGER, 2, where);
  s.contact_force = readArray<double>(group, "contact_force", d, H5T_FLOAT, 3, where);
  return s;
}

// ---- XDMF

std::string xmlEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else if (c == '\'')
      out += "&apos;";
    else
      out += c;
  }
  return out;
}

std::string xdmfText(const std::string& h5_name, const std::vector<SnapshotShape>& shapes) {
  const std::string file = xmlEscape(h5_name);
  std::string x;
  const auto item = [&](const std::string& indent, const std::string& dims, const char* number_type, int precision,
                        const std::string& dataset) {
    x += indent + "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number_type + "\" Precision=\"" +
         std::to_string(precision) + "\" Format=\"HDF\">" + file + ":" + dataset + "</DataItem>\n";
  };
  x += "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n";
  x += "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  x += "  <Domain>\n";
  x += "    <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    const SnapshotShape& s = shapes[k];
    const std::string g = "/snapshots/" + snapshotName(k) + "/";
    const std::string n = std::to_string(s.particles), m = std::to_string(s.contacts);
    x += "      <Grid Name=\"" + snapshotName(k) + "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
    x += "        <Time Value=\"" + roundTrip(s.time) + "\"/>\n";
    // ParaView's XDMF (2) reader fails on zero-length HDF5 items, so empty
    // parts are left out: no grids without particles, no connectivity or force
    // without contacts (the Xdmf3 readers accept either form).
    if (s.particles == 0) {
      x += "      </Grid>\n";
      continue;
    }
    x += "        <Grid Name=\"particles\" GridType=\"Uniform\">\n";
    x += "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n + "\" NodesPerElement=\"1\"/>\n";
    x += "          <Geometry GeometryType=\"XYZ\">\n";
    item("            ", n + " 3", "Float", 8, g + "position");
    x += "          </Geometry>\n";
    const auto attribute = [&](const char* name, const char* type, const std::string& dims, const char* number_type,
                               int precision, const char* center, const std::string& dataset) {
      x += std::string("          <Attribute Name=\"") + name + "\" AttributeType=\"" + type + "\" Center=\"" + center +
           "\">\n";
      item("            ", dims, number_type, precision, g + dataset);
      x += "          </Attribute>\n";
    };
    attribute("radius", "Scalar", n, "Float", 8, "Node", "radius");
    attribute("velocity", "Vector", n + " 3", "Float", 8, "Node", "velocity");
    attribute("angular_velocity", "Vector", n + " 3", "Float", 8, "Node", "angular_velocity");
    attribute("id", "Scalar", n, "Int", 8, "Node", "id");
    x += "        </Grid>\n";
    x += "        <Grid Name=\"contacts\" GridType=\"Uniform\">\n";
    x += "          <Topology TopologyType=\"Polyline\" NumberOfElements=\"" + m + "\" NodesPerElement=\"2\"";
    if (s.contacts == 0) {
      x += "/>\n";
    } else {
      x += ">\n";
      item("            ", m + " 2", "Int", 4, g + "contact_pairs");
      x += "          </Topology>\n";
    }
    x += "          <Geometry GeometryType=\"XYZ\">\n";
    item("            ", n + " 3", "Float", 8, g + "position");
    x += "          </Geometry>\n";
    if (s.contacts != 0) attribute("force", "Vector", m + " 3", "Float", 8, "Cell", "contact_force");
    x += "        </Grid>\n";
    x += "      </Grid>\n";
  }
  x += "    </Grid>\n";
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

void writeTextFile(const fs::path& path, const std::string& text) {
  const fs::path partial = path.string() + ".partial";
  try {
    {
      std::ofstream out(partial, std::ios::binary);
      if (!out) fail(path.string(), "cannot write '" + partial.string() + "' (folder not writable?)");
      out << text;
      out.close();
      if (!out) fail(path.string(), "writing '" + partial.string() + "' failed");
    }
    std::error_code ec;
    fs::rename(partial, path, ec);
    if (ec) fail(path.string(), "cannot rename '" + partial.string() + "' to it: " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw;
  }
}

// ---- the result file

// Writes everything into `partial` and returns the snapshots' shapes for the XDMF.
std::vector<SnapshotShape> writeResultContent(const fs::path& partial, const std::string& where,
                                              const ResultMetadata& meta, const std::vector<Table>& tables,
                                              const std::vector<Scalar>& summary,
                                              const std::vector<fs::path>& snapshot_files) {
  // The root group keeps the metadata attributes in the order given.
  const h5::PropList fcpl = h5::createPropList(H5P_FILE_CREATE, where);
  h5::check(H5Pset_attr_creation_order(fcpl.id(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
            where + ": cannot set attribute creation order");
  // Semi close: closing the file with an object still open fails instead of
  // silently deferring the flush past the rename.
  const h5::PropList fapl = h5::createPropList(H5P_FILE_ACCESS, where);
  h5::check(H5Pset_fclose_degree(fapl.id(), H5F_CLOSE_SEMI), where + ": cannot set the close degree");
  h5::File file = h5::createFile(partial.string(), fcpl.id(), fapl.id());

  writeFormatAttributes(file.id(), kResultFormat, where);
  for (const auto& [name, value] : meta.attributes) writeStringAttribute(file.id(), name, value, where);
  writeStringDataset(file.id(), "case", meta.case_text, where + ":");
  {
    const std::string at = where + ":/series";
    const h5::Group series = createOrderedGroup(file.id(), "series", at);
    for (const Table& table : tables) {
      const std::string table_at = at + "/" + table.name;
      const h5::Group group = createOrderedGroup(series.id(), table.name, at);
      for (const Column& column : table.columns)
        writeArray(group.id(), column.name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, column.values, 0, kChunkRows,
                   column.unit, table_at);
    }
  }
  {
    const std::string at = where + ":/summary";
    const h5::Group group = createOrderedGroup(file.id(), "summary", at);
    for (const Scalar& s : summary) {
      const std::string scalar_at = at + "/" + s.name;
      const h5::Dataspace space = h5::scalarSpace(scalar_at);
      const h5::Dataset dataset(
          H5Dcreate2(group.id(), s.name.c_str(), H5T_IEEE_F64LE, space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          scalar_at + ": cannot create the dataset");
      h5::check(H5Dwrite(dataset.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &s.value),
                scalar_at + ": cannot write the value");
      writeStringAttribute(dataset.id(), "unit", s.unit, scalar_at);
    }
  }
  std::vector<SnapshotShape> shapes;
  {
    const std::string at = where + ":/snapshots";
    const h5::Group group = h5::createGroup(file.id(), "snapshots", at);
    for (std::size_t k = 0; k < snapshot_files.size(); ++k) {
      const std::string source = snapshot_files[k].string();
      try {
        std::error_code ec;
        if (!fs::is_regular_file(snapshot_files[k], ec)) fail(source, "no such snapshot file");
        const h5::File snapshot = h5::openFile(source);
        checkFormat(snapshot.id(), kSnapshotFormat, source);
        {
          const h5::Group source_group = h5::openGroup(snapshot.id(), kSnapshotGroup, source);
          shapes.push_back(inspectSnapshotGroup(source_group.id(), source + ":/" + kSnapshotGroup));
        }
        h5::check(H5Ocopy(snapshot.id(), kSnapshotGroup, group.id(), snapshotName(k).c_str(), H5P_DEFAULT, H5P_DEFAULT),
                  source + ": cannot copy the snapshot in");
      } catch (const std::exception& e) {
        fail(where, "snapshot " + std::to_string(k) + ": " + e.what());
      }
    }
  }
  writeCompleteAttribute(file.id(), where);
  file.close(where + ": cannot finish writing '" + partial.string() + "'");
  return shapes;
}

}  // namespace

void writeSnapshotFile(const fs::path& path, const ParticleSnapshot& s) {
  const std::string where = path.string();
  checkSnapshot(s, where);
  checkFolder(path);
  const fs::path partial = where + ".partial";
  try {
    const h5::PropList fapl = h5::createPropList(H5P_FILE_ACCESS, where);
    h5::check(H5Pset_fclose_degree(fapl.id(), H5F_CLOSE_SEMI), where + ": cannot set the close degree");
    h5::File file = h5::createFile(partial.string(), H5P_DEFAULT, fapl.id());
    writeFormatAttributes(file.id(), kSnapshotFormat, where);
    {
      const h5::Group group = h5::createGroup(file.id(), kSnapshotGroup, where);
      writeSnapshotGroup(group.id(), s, where + ":/" + kSnapshotGroup);
    }
    writeCompleteAttribute(file.id(), where);
    file.close(where + ": cannot finish writing '" + partial.string() + "'");
    std::error_code ec;
    fs::rename(partial, path, ec);
    if (ec) fail(where, "cannot rename '" + partial.string() + "' to it: " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw;
  }
}

ParticleSnapshot readSnapshotFile(const fs::path& path) {
  const std::string where = path.string();
  const h5::File file = h5::openFile(where);
  checkFormat(file.id(), kSnapshotFormat, where);
  const h5::Group group = h5::openGroup(file.id(), kSnapshotGroup, where);
  return readSnapshotGroup(group.id(), where + ":/" + kSnapshotGroup);
}

void writeResultFile(const fs::path& path, const ResultMetadata& meta, const std::vector<Table>& tables,
                     const std::vector<Scalar>& summary, const std::vector<fs::path>& snapshot_files) {
  const std::string where = path.string();
  fs::path xmf = path;
  xmf.replace_extension(".xmf");
  if (xmf == path) fail(where, "a result file cannot have the extension .xmf: its XDMF side file takes that name");

  // Everything that can be checked before touching the disk is.
  for (const auto& [name, value] : meta.attributes) {
    checkName(name, "metadata attribute", where);
    if (isReserved(name)) fail(where, "metadata attribute name '" + name + "' is reserved by the format");
    checkNoNul(value, "metadata attribute '" + name + "'", where);
  }
  checkNoNul(meta.case_text, "the case text", where);
  for (const Table& table : tables) {
    checkName(table.name, "table", where);
    for (const Column& column : table.columns) {
      checkName(column.name, "column", where + ":/series/" + table.name);
      checkNoNul(column.unit, "the unit of column '" + column.name + "'", where + ":/series/" + table.name);
      if (column.values.size() != table.columns.front().values.size())
        fail(where, "table '" + table.name + "' column '" + column.name + "' has " +
                        std::to_string(column.values.size()) + " rows, column '" + table.columns.front().name +
                        "' has " + std::to_string(table.columns.front().values.size()));
    }
  }
  for (const Scalar& s : summary) {
    checkName(s.name, "summary", where);
    checkNoNul(s.unit, "the unit of summary '" + s.name + "'", where);
  }
  if (snapshot_files.size() > kMaxSnapshots)
    fail(where, std::to_string(snapshot_files.size()) + " snapshots, the format holds at most " +
                    std::to_string(kMaxSnapshots));
  checkFolder(path);

  const fs::path partial = where + ".partial";
  std::vector<SnapshotShape> shapes;
  try {
    shapes = writeResultContent(partial, where, meta, tables, summary, snapshot_files);
    // An .xmf left by an earlier run would describe other snapshots.
    std::error_code ec;
    fs::remove(xmf, ec);
    fs::rename(partial, path, ec);
    if (ec) fail(where, "cannot rename '" + partial.string() + "' to it: " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw;
  }
  try {
    writeTextFile(xmf, xdmfText(path.filename().string(), shapes));
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string(e.what()) + " (the result " + where + " itself is complete)");
  }
}

ResultFile readResultFile(const fs::path& path) {
  const std::string where = path.string();
  const h5::File file = h5::openFile(where);
  checkFormat(file.id(), kResultFormat, where);

  ResultFile r;
  r.complete = true;
  for (const std::string& name : attributeNames(file.id(), where)) {
    if (isReserved(name) || !isStringAttribute(file.id(), name, where)) continue;  // others are not metadata
    r.meta.attributes.emplace_back(name, readStringAttribute(file.id(), name, where));
  }
  r.meta.case_text = readStringDataset(file.id(), "case", where + ":");
  {
    const std::string at = where + ":/series";
    const h5::Group series = h5::openGroup(file.id(), "series", where);
    for (const std::string& table_name : linkNames(series.id(), at)) {
      const std::string table_at = at + "/" + table_name;
      const h5::Group group = h5::openGroup(series.id(), table_name, at);
      Table& table = r.tables.emplace_back();
      table.name = table_name;
      for (const std::string& column_name : linkNames(group.id(), table_at)) {
        Column& column = table.columns.emplace_back();
        column.name = column_name;
        column.values =
            readArray<double>(group.id(), column_name, H5T_NATIVE_DOUBLE, H5T_FLOAT, 0, table_at, &column.unit);
        if (column.values.size() != table.columns.front().values.size()) fail(table_at, "columns of different lengths");
      }
    }
  }
  {
    const std::string at = where + ":/summary";
    const h5::Group group = h5::openGroup(file.id(), "summary", where);
    for (const std::string& name : linkNames(group.id(), at)) {
      const std::string scalar_at = at + "/" + name;
      const h5::Dataset dataset = h5::openDataset(group.id(), name, at);
      const h5::Dataspace space(H5Dget_space(dataset.id()), scalar_at + ": cannot read its shape");
      if (H5Sget_simple_extent_npoints(space.id()) != 1) fail(scalar_at, "is not a single number");
      Scalar& s = r.summary.emplace_back();
      s.name = name;
      h5::check(H5Dread(dataset.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &s.value),
                scalar_at + ": cannot read the value");
      s.unit = readStringAttribute(dataset.id(), "unit", scalar_at);
    }
  }
  {
    const h5::Group group = h5::openGroup(file.id(), "snapshots", where);
    H5G_info_t info;
    h5::check(H5Gget_info(group.id(), &info), where + ":/snapshots: cannot list the group");
    r.snapshot_count = info.nlinks;
  }
  return r;
}

ParticleSnapshot readSnapshot(const fs::path& result, std::size_t k) {
  const std::string where = result.string();
  const h5::File file = h5::openFile(where);
  checkFormat(file.id(), kResultFormat, where);
  const h5::Group snapshots = h5::openGroup(file.id(), "snapshots", where);
  H5G_info_t info;
  h5::check(H5Gget_info(snapshots.id(), &info), where + ":/snapshots: cannot list the group");
  if (k >= info.nlinks)
    fail(where, "has " + std::to_string(info.nlinks) + " snapshots, no snapshot " + std::to_string(k));
  const h5::Group group = h5::openGroup(snapshots.id(), snapshotName(k), where + ":/snapshots");
  return readSnapshotGroup(group.id(), where + ":/snapshots/" + snapshotName(k));
}

bool isCompleteResult(const fs::path& path) noexcept {
  try {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return false;
    const h5::File file = h5::openFile(path.string());
    checkFormat(file.id(), kResultFormat, path.string());
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace dem
