// One component of a packed particle field. The fields the pair kernel reads
// together are stored as records of four doubles (position and radius;
// velocity and inverse mass; angular velocity and inverse inertia), so that
// one 32-byte load brings a particle's whole record. A Lane reads one
// component of such records as if it were an array: element i is base[4 i].
#pragma once

#include <cstddef>
#include <type_traits>

namespace dem {

inline constexpr std::size_t kRecordWidth = 4;

template <class T>
class Lane {
 public:
  Lane() = default;
  explicit Lane(T* base) : base_(base) {}
  // A mutable lane reads as a const one.
  operator Lane<const T>() const requires(!std::is_const_v<T>) { return Lane<const T>(base_); }

  T& operator[](std::size_t i) const { return base_[kRecordWidth * i]; }

 private:
  T* base_ = nullptr;
};

}  // namespace dem
