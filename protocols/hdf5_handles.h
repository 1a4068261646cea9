// Small owners for HDF5 C API identifiers (hid_t): every early return or
// exception closes what was opened. A failed call throws std::runtime_error
// whose message names the file (and object) and carries HDF5's own reason.
#pragma once

#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace dem::h5 {

// HDF5 prints its whole error stack to stderr on every failure, also on those a
// caller expects and handles; the reason goes into the exception instead. The
// setting is per thread in a thread-safe HDF5, so each file opening repeats it.
inline void silenceErrorPrinting() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// The innermost message of the current error stack, which says the most
// ("unable to open file: name = ..., errno = 2, ..."); empty when there is none.
inline std::string lastErrorDetail() {
  std::string detail;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
      },
      &detail);
  return detail;
}

[[noreturn]] inline void fail(const std::string& what) {
  const std::string detail = lastErrorDetail();
  throw std::runtime_error(detail.empty() ? what : what + " (HDF5: " + detail + ")");
}

inline herr_t check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
  return status;
}

template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  // Takes ownership; a negative id is the C API's failure and throws `what`.
  Handle(hid_t id, const std::string& what) : id_(id) {
    if (id_ < 0) fail(what);
  }
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t id() const { return id_; }

  // Closes now and reports failure: closing a file flushes it, so that status
  // decides whether the file is whole (the destructor has to ignore it).
  void close(const std::string& what) {
    const hid_t id = std::exchange(id_, H5I_INVALID_HID);
    if (id >= 0) check(Close(id), what);
  }

 private:
  void reset() noexcept {
    if (id_ >= 0) Close(std::exchange(id_, H5I_INVALID_HID));
  }

  hid_t id_ = H5I_INVALID_HID;
};

using File = Handle<H5Fclose>;
using Group = Handle<H5Gclose>;
using Dataset = Handle<H5Dclose>;
using Dataspace = Handle<H5Sclose>;
using PropList = Handle<H5Pclose>;
using Type = Handle<H5Tclose>;
using Attribute = Handle<H5Aclose>;

// Creates (truncating) `path`; the property lists are H5P_DEFAULT or owned by the caller.
inline File createFile(const std::string& path, hid_t fcpl = H5P_DEFAULT, hid_t fapl = H5P_DEFAULT) {
  silenceErrorPrinting();
  return File(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, fapl), path + ": cannot create the HDF5 file");
}

inline File openFile(const std::string& path, unsigned flags = H5F_ACC_RDONLY) {
  silenceErrorPrinting();
  return File(H5Fopen(path.c_str(), flags, H5P_DEFAULT), path + ": cannot open as an HDF5 file");
}

// `where` names the location for messages, e.g. "run.h5:/series".
inline Group createGroup(hid_t loc, const std::string& name, const std::string& where, hid_t gcpl = H5P_DEFAULT) {
  return Group(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT),
               where + ": cannot create group '" + name + "'");
}

inline Group openGroup(hid_t loc, const std::string& name, const std::string& where) {
  return Group(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), where + ": no group '" + name + "'");
}

inline Dataset openDataset(hid_t loc, const std::string& name, const std::string& where) {
  return Dataset(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), where + ": no dataset '" + name + "'");
}

inline Attribute openAttribute(hid_t object, const std::string& name, const std::string& where) {
  return Attribute(H5Aopen(object, name.c_str(), H5P_DEFAULT), where + ": no attribute '" + name + "'");
}

inline PropList createPropList(hid_t cls, const std::string& where) {
  return PropList(H5Pcreate(cls), where + ": cannot create a property list");
}

inline Type copyType(hid_t type, const std::string& where) {
  return Type(H5Tcopy(type), where + ": cannot copy a datatype");
}

inline Dataspace scalarSpace(const std::string& where) {
  return Dataspace(H5Screate(H5S_SCALAR), where + ": cannot create a scalar dataspace");
}

inline Dataspace simpleSpace(int rank, const hsize_t* dims, const hsize_t* max_dims, const std::string& where) {
  return Dataspace(H5Screate_simple(rank, dims, max_dims), where + ": cannot create a dataspace");
}

}  // namespace dem::h5
