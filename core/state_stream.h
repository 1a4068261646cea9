// A small binary format for checkpoints: a sequence of named blocks of
// trivially copyable elements, behind a magic string and a format version, and
// closed by a 64-bit FNV-1a checksum of every byte before it.
//
// Layout (native byte order; checkpoints are for resuming on the same kind of
// machine, bit for bit, not for exchange):
//   "DEMSTATE"  u32 format version
//   per block:  u32 name length, name, u64 element size, u64 element count, elements
//   "checksum" block: one u64, FNV-1a over every byte before its payload
//
// The reader checks every block's name and element size against what the
// caller expects, and throws StateError (never crashes) on anything else.
#pragma once

#include <algorithm>
#include <cstdint>
#include <istream>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace dem {

// A checkpoint that cannot be read: damaged, truncated, or of another layout.
class StateError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint64_t kFnvOffsetBasis = 14695981039346656037ull;
inline constexpr std::uint64_t kFnvPrime = 1099511628211ull;

// FNV-1a, 64 bit, continued from `hash`.
inline std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t hash = kFnvOffsetBasis) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < bytes; ++k) hash = (hash ^ p[k]) * kFnvPrime;
  return hash;
}

inline constexpr std::uint32_t kStateFormatVersion = 1;
inline constexpr std::size_t kMaxBlockNameLength = 255;

// What a block may hold directly. bool and enums are excluded because an
// arbitrary byte read back into one is undefined behaviour: use writeBool /
// writeEnum, which check the value on the way in.
template <class T>
concept StateElement =
    std::is_trivially_copyable_v<T> && !std::is_same_v<T, bool> && !std::is_enum_v<T> && !std::is_pointer_v<T>;
template <class T>
concept StateEnum = std::is_enum_v<T>;

class StateWriter {
 public:
  // Writes the magic string and the format version.
  explicit StateWriter(std::ostream& out);

  // count elements of element_size bytes each, from data.
  void writeBlock(std::string_view name, const void* data, std::size_t element_size, std::size_t count);

  template <StateElement T>
  void write(std::string_view name, const T& value) {
    writeBlock(name, &value, sizeof(T), 1);
  }
  void writeBool(std::string_view name, bool value);
  template <StateEnum E>
  void writeEnum(std::string_view name, E value) {
    write(name, static_cast<std::int64_t>(value));
  }
  void writeString(std::string_view name, std::string_view value);
  // std::vector and AlignedVector alike.
  template <StateElement T, class Alloc>
  void writeVector(std::string_view name, const std::vector<T, Alloc>& v) {
    writeBlock(name, v.data(), sizeof(T), v.size());
  }

  // Appends the checksum. Nothing may be written after it.
  void finish();
  std::uint64_t bytesWritten() const { return written_; }

 private:
  void put(const void* data, std::size_t bytes);

  std::ostream& out_;
  std::uint64_t hash_ = kFnvOffsetBasis;
  std::uint64_t written_ = 0;
  bool finished_ = false;
};

class StateReader {
 public:
  // Reads and checks the magic string and the format version. `size` is the
  // checkpoint's length in bytes from the stream's current position, when
  // known: every element count is then checked against the bytes left before
  // anything is allocated. Without it, blocks are read in bounded chunks, so a
  // damaged count still fails as "truncated" rather than as a huge allocation.
  explicit StateReader(std::istream& in, std::optional<std::uint64_t> size = std::nullopt);

  // Bytes from the current position to the end, for seekable streams (files,
  // string streams); nullopt otherwise. Leaves the position where it was.
  static std::optional<std::uint64_t> remainingBytes(std::istream& in);

  // Exactly `count` elements of element_size bytes into data.
  void readBlock(std::string_view name, void* data, std::size_t element_size, std::size_t count);

  template <StateElement T>
  T read(std::string_view name) {
    T value;
    readBlock(name, &value, sizeof(T), 1);
    return value;
  }
  bool readBool(std::string_view name);
  // An enum whose values run from 0 to `last`; anything else is damage.
  template <StateEnum E>
  E readEnum(std::string_view name, E last) {
    const std::int64_t v = read<std::int64_t>(name);
    if (v < 0 || v > static_cast<std::int64_t>(last)) fail(name, "holds " + std::to_string(v) + ", out of range");
    return static_cast<E>(v);
  }
  std::string readString(std::string_view name);
  // Replaces the contents of v with the block's elements, however many there are.
  template <StateElement T, class Alloc>
  void readVector(std::string_view name, std::vector<T, Alloc>& v) {
    readElements(name, v, sizeof(T));
  }

  // Reads the checksum and compares it with every byte read. Call it before
  // trusting anything read: damage inside a block's elements shows only here.
  void finish();

  std::uint32_t formatVersion() const { return version_; }
  std::uint64_t bytesRead() const { return consumed_; }

 private:
  // Reads a block header, checks name and element size, and returns the count
  // (checked against the bytes left when the size is known).
  std::uint64_t beginBlock(std::string_view name, std::size_t element_size, bool checksum_follows = true);
  void take(void* data, std::size_t bytes);
  [[noreturn]] void fail(std::string_view block, const std::string& what) const;

  template <class Container>
  void readElements(std::string_view name, Container& out, std::size_t element_size) {
    const std::uint64_t count = beginBlock(name, element_size);
    out.clear();
    const std::uint64_t chunk = size_ ? count : std::max<std::uint64_t>(1, kChunkBytes / element_size);
    for (std::uint64_t done = 0; done < count;) {
      const std::uint64_t n = std::min(count - done, chunk);
      out.resize(static_cast<std::size_t>(done + n));
      take(reinterpret_cast<char*>(out.data()) + done * element_size, static_cast<std::size_t>(n * element_size));
      done += n;
    }
  }

  static constexpr std::uint64_t kChunkBytes = 1u << 20;

  std::istream& in_;
  std::optional<std::uint64_t> size_;
  std::uint64_t hash_ = kFnvOffsetBasis;
  std::uint64_t consumed_ = 0;
  std::uint32_t version_ = 0;
  bool finished_ = false;
};

}  // namespace dem
