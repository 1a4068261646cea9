// Arithmetic on whole 4-double particle records (lane.h), written with GCC's
// vector extensions: one code path that g++ turns into 256-bit instructions
// where the CPU has AVX and into pairs of SSE2 instructions where it has not.
#pragma once

#include <cstdint>
#include <cstring>

namespace dem {

using Record = double __attribute__((vector_size(32)));
using RecordMask = std::int64_t __attribute__((vector_size(32)));  // -1: lane selected, 0: not

// Whether a record fits one vector register (AVX). Without AVX each record
// operation is two SSE2 instructions and each select three, and the kernels
// that would pay more for that than they save take their scalar paths.
#ifdef __AVX__
inline constexpr bool kRecordInOneRegister = true;
#else
inline constexpr bool kRecordInOneRegister = false;
#endif

inline Record loadRecord(const double* p) {
  Record r;
  std::memcpy(&r, p, sizeof r);
  return r;
}
inline void storeRecord(double* p, Record r) { std::memcpy(p, &r, sizeof r); }

// Half a record: two doubles, one SSE2 register.
using HalfRecord = double __attribute__((vector_size(16)));
using HalfRecordMask = std::int64_t __attribute__((vector_size(16)));

inline HalfRecord loadHalfRecord(const double* p) {
  HalfRecord r;
  std::memcpy(&r, p, sizeof r);
  return r;
}
inline void storeHalfRecord(double* p, HalfRecord r) { std::memcpy(p, &r, sizeof r); }

// The lanes of a vector quantity, (x, y, z); the fourth holds a scalar field.
inline constexpr RecordMask kVectorLanes = {-1, -1, -1, 0};

// Lane by lane: m ? a : b.
inline Record select(RecordMask m, Record a, Record b) { return m ? a : b; }

// |a| lane by lane: the sign bit cleared.
inline Record absolute(Record a) {
  return reinterpret_cast<Record>(reinterpret_cast<RecordMask>(a) & std::int64_t{0x7fffffffffffffff});
}

// +1, -1 or 0 by the sign of each lane (0 for zero).
inline Record signOf(Record a) {
  const Record zero = {0.0, 0.0, 0.0, 0.0};
  const Record one = {1.0, 1.0, 1.0, 1.0};
  return (a > 0.0 ? one : zero) - (a < 0.0 ? one : zero);
}

// kVectorLanes when b, else no lane; from integer arithmetic, so that g++
// emits no branch (a flag such as locked rotation may alternate at random).
inline RecordMask maskIf(bool b) { return kVectorLanes & -static_cast<std::int64_t>(b); }

}  // namespace dem
