// A std::vector whose storage starts on a 64-byte boundary, so that every
// particle field begins on a cache line and SIMD loads of its head are aligned.
// Arrays of several megabytes start on a 2 MiB boundary and ask the kernel
// for transparent huge pages: beyond the L3 the passes' partner accesses
// land anywhere in hundreds of megabytes, of which the TLB holds only a few
// with 4 KiB pages (1M particles 4-5 % faster a step on a Zen 5).
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <new>
#include <utility>
#include <vector>

namespace dem {

inline constexpr std::size_t kFieldAlignment = 64;
inline constexpr std::size_t kHugePage = std::size_t{1} << 21;
// Arrays from this size on get huge pages (smaller ones would waste most of theirs).
inline constexpr std::size_t kHugePageArrayBytes = 4 * kHugePage;

// The alignment of an allocation of `bytes`.
inline constexpr std::size_t arrayAlignment(std::size_t bytes) {
  return bytes >= kHugePageArrayBytes ? kHugePage : kFieldAlignment;
}

template <class T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    void* p = ::operator new(bytes, std::align_val_t(arrayAlignment(bytes)));
    // Advice only: where the kernel has no huge pages the array works as before.
    if (bytes >= kHugePageArrayBytes) madvise(p, bytes - bytes % kHugePage, MADV_HUGEPAGE);
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    ::operator delete(p, std::align_val_t(arrayAlignment(n * sizeof(T))));
  }

  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

// The memory a vector holds (its capacity), bytes.
template <class V>
std::size_t bytesOf(const V& v) {
  return v.capacity() * sizeof(typename V::value_type);
}

// The same storage, but resize() leaves the new elements default-initialised
// (for plain numbers and records: unwritten), for arrays that a parallel pass
// then fills whole. A serial zero fill would make one thread take every fresh
// page's first-touch fault, which on these VMs costs about 8 us a 4 KiB page
// (docs/performance.md, "Force-list refreshes in the list's own arrays").
template <class T>
struct FillLaterAllocator : AlignedAllocator<T> {
  FillLaterAllocator() noexcept = default;
  template <class U>
  FillLaterAllocator(const FillLaterAllocator<U>&) noexcept {}

  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

template <class T>
using FillLaterVector = std::vector<T, FillLaterAllocator<T>>;

}  // namespace dem
