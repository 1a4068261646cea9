#include "state_stream.h"

#include <cstring>

namespace dem {

namespace {

constexpr char kMagic[8] = {'D', 'E', 'M', 'S', 'T', 'A', 'T', 'E'};
constexpr std::string_view kChecksumBlock = "checksum";

// A name read from a damaged stream may hold any bytes: show only printable ones.
std::string printable(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c < 0x20 || c > 0x7e) c = '?';
  return out;
}

[[noreturn]] void truncated() { throw StateError("checkpoint is truncated"); }

}  // namespace

// --- StateWriter

StateWriter::StateWriter(std::ostream& out) : out_(out) {
  put(kMagic, sizeof kMagic);
  put(&kStateFormatVersion, sizeof kStateFormatVersion);
}

void StateWriter::put(const void* data, std::size_t bytes) {
  if (bytes == 0) return;
  out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  if (!out_)
    throw StateError("checkpoint could not be written: the stream failed after " + std::to_string(written_) + " bytes");
  hash_ = fnv1a64(data, bytes, hash_);
  written_ += bytes;
}

void StateWriter::writeBlock(std::string_view name, const void* data, std::size_t element_size, std::size_t count) {
  if (finished_) throw std::logic_error("checkpoint block '" + std::string(name) + "' written after finish()");
  if (name.empty() || name.size() > kMaxBlockNameLength)
    throw std::invalid_argument("checkpoint block names have 1 to 255 bytes");
  if (name == kChecksumBlock) throw std::invalid_argument("checkpoint block name 'checksum' is reserved");
  if (element_size == 0) throw std::invalid_argument("checkpoint block '" + std::string(name) + "': element size 0");
  const std::uint32_t name_length = static_cast<std::uint32_t>(name.size());
  const std::uint64_t header[2] = {element_size, count};
  put(&name_length, sizeof name_length);
  put(name.data(), name.size());
  put(header, sizeof header);
  put(data, element_size * count);
}

void StateWriter::writeBool(std::string_view name, bool value) {
  const std::uint8_t byte = value ? 1 : 0;
  write(name, byte);
}

void StateWriter::writeString(std::string_view name, std::string_view value) {
  writeBlock(name, value.data(), 1, value.size());
}

void StateWriter::finish() {
  if (finished_) throw std::logic_error("checkpoint finished twice");
  const std::uint32_t name_length = static_cast<std::uint32_t>(kChecksumBlock.size());
  const std::uint64_t header[2] = {sizeof(std::uint64_t), 1};
  put(&name_length, sizeof name_length);
  put(kChecksumBlock.data(), kChecksumBlock.size());
  put(header, sizeof header);
  // The checksum covers everything up to here, its own header included.
  const std::uint64_t checksum = hash_;
  put(&checksum, sizeof checksum);
  out_.flush();
  if (!out_) throw StateError("checkpoint could not be written: the stream failed while flushing");
  finished_ = true;
}

// --- StateReader

StateReader::StateReader(std::istream& in, std::optional<std::uint64_t> size) : in_(in), size_(size) {
  char magic[sizeof kMagic];
  take(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0)
    throw StateError("not a checkpoint: the stream does not start with 'DEMSTATE'");
  take(&version_, sizeof version_);
  if (version_ != kStateFormatVersion)
    throw StateError("checkpoint format version " + std::to_string(version_) + " is not supported (this build reads " +
                     std::to_string(kStateFormatVersion) + ")");
}

std::optional<std::uint64_t> StateReader::remainingBytes(std::istream& in) {
  if (!in) return std::nullopt;
  const std::istream::pos_type here = in.tellg();
  if (here == std::istream::pos_type(-1)) return std::nullopt;
  in.seekg(0, std::ios::end);
  const std::istream::pos_type end = in.tellg();
  in.clear();
  in.seekg(here);
  if (end == std::istream::pos_type(-1) || end < here || !in) return std::nullopt;
  return static_cast<std::uint64_t>(end - here);
}

void StateReader::take(void* data, std::size_t bytes) {
  if (bytes == 0) return;
  if (size_ && bytes > *size_ - std::min(*size_, consumed_)) truncated();
  in_.read(static_cast<char*>(data), static_cast<std::streamsize>(bytes));
  if (static_cast<std::size_t>(in_.gcount()) != bytes) truncated();
  hash_ = fnv1a64(data, bytes, hash_);
  consumed_ += bytes;
}

void StateReader::fail(std::string_view block, const std::string& what) const {
  throw StateError("checkpoint block '" + printable(block) + "' " + what);
}

std::uint64_t StateReader::beginBlock(std::string_view name, std::size_t element_size, bool checksum_follows) {
  if (finished_) throw std::logic_error("checkpoint block '" + std::string(name) + "' read after finish()");
  std::uint32_t name_length = 0;
  take(&name_length, sizeof name_length);
  if (name_length == 0 || name_length > kMaxBlockNameLength)
    throw StateError("checkpoint block '" + printable(name) + "' expected, found a name of " +
                     std::to_string(name_length) + " bytes: the file is damaged");
  std::string found(name_length, '\0');
  take(found.data(), found.size());
  if (found != name)
    throw StateError("checkpoint block '" + printable(name) + "' expected, found '" + printable(found) + "'");
  std::uint64_t header[2] = {0, 0};
  take(header, sizeof header);
  const std::uint64_t stored_size = header[0], count = header[1];
  if (stored_size != element_size)
    fail(name, "has elements of " + std::to_string(stored_size) + " bytes, expected " + std::to_string(element_size));
  if (size_) {
    // The checksum block (name length, name, header, u64) comes after every other block.
    const std::uint64_t trailer =
        checksum_follows ? sizeof(std::uint32_t) + kChecksumBlock.size() + 3 * sizeof(std::uint64_t) : 0;
    const std::uint64_t left = *size_ - std::min(*size_, consumed_ + trailer);
    if (count > left / element_size)
      throw StateError("checkpoint is truncated: block '" + printable(name) + "' holds " + std::to_string(count) +
                       " elements of " + std::to_string(element_size) + " bytes, " + std::to_string(left) +
                       " bytes remain");
  }
  return count;
}

void StateReader::readBlock(std::string_view name, void* data, std::size_t element_size, std::size_t count) {
  const std::uint64_t stored = beginBlock(name, element_size);
  if (stored != count) fail(name, "holds " + std::to_string(stored) + " elements, expected " + std::to_string(count));
  take(data, element_size * count);
}

bool StateReader::readBool(std::string_view name) {
  const auto byte = read<std::uint8_t>(name);
  if (byte > 1) fail(name, "holds " + std::to_string(byte) + ", not a bool");
  return byte == 1;
}

std::string StateReader::readString(std::string_view name) {
  std::string s;
  readElements(name, s, 1);
  return s;
}

void StateReader::finish() {
  if (finished_) throw std::logic_error("checkpoint finished twice");
  const std::uint64_t count = beginBlock(kChecksumBlock, sizeof(std::uint64_t), false);
  if (count != 1) fail(kChecksumBlock, "holds " + std::to_string(count) + " elements, expected 1");
  const std::uint64_t expected = hash_;
  std::uint64_t stored = 0;
  take(&stored, sizeof stored);
  if (stored != expected) throw StateError("checkpoint checksum does not match: the file is damaged");
  if (size_ && consumed_ != *size_)
    throw StateError("checkpoint has " + std::to_string(*size_ - consumed_) +
                     " bytes after its checksum: the file is damaged");
  finished_ = true;
}

}  // namespace dem
