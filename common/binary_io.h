#pragma once
// Little-endian binary helpers and the one on-disk frame every es-rl file uses (checkpoints, replay snapshots):
//   magic (8 bytes) | format version (u32) | payload size (u64) | payload CRC32 (u32) | payload
// A frame is written to a temporary file, flushed and renamed, so a reader sees either the old file or the whole
// new one; a torn or corrupted file fails its size or checksum and is refused, never half-loaded.

#include <cstdint>
#include <functional>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

namespace es {

uint32_t crc32(const void* data, size_t size, uint32_t seed = 0);

class BinaryWriter {
 public:
  explicit BinaryWriter(std::ostream& out) : out_(out) {}
  template <typename T>
  void pod(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.write(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void bytes(const void* data, size_t size) {
    out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  // The underlying stream, for types that serialize themselves onto a std::ostream.
  std::ostream& stream() { return out_; }
  void string(std::string_view s) {
    pod<uint64_t>(s.size());
    bytes(s.data(), s.size());
  }

 private:
  std::ostream& out_;
};

// Every read names what it was reading, so a truncated file says where it ended.
class BinaryReader {
 public:
  BinaryReader(std::istream& in, std::string context) : in_(in), context_(std::move(context)) {}
  template <typename T>
  T pod(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    bytes(&value, sizeof(T), what);
    return value;
  }
  void bytes(void* data, size_t size, const char* what) {
    in_.read(static_cast<char*>(data), static_cast<std::streamsize>(size));
    if (static_cast<size_t>(in_.gcount()) != size) fail(std::string("truncated while reading ") + what);
  }
  std::string string(const char* what, size_t max_size = 1 << 20);
  std::istream& stream() { return in_; }
  [[noreturn]] void fail(const std::string& message) const { throw std::runtime_error(context_ + ": " + message); }

 private:
  std::istream& in_;
  std::string context_;
};

// Puts the finished file tmp in path's place so that a power cut leaves one or the other whole: fsync, rename,
// fsync of the directory. A failed fsync removes tmp and throws, naming path, leaving path as it was.
void replace_file(const std::string& tmp, const std::string& path);
// Writes what `write` puts into the stream to path, atomically: beside it, then replace_file. Throws naming path
// when the write fails (a full disk), leaving path as it was.
void write_file_whole(const std::string& path, const std::function<void(std::ostream&)>& write);
// Writes magic/version/payload as one frame to path, atomically (write_file_whole).
void write_framed_file(const std::string& path, std::string_view magic, uint32_t version, std::string_view payload);
// Reads and checks a frame; returns the payload. Throws std::runtime_error naming the path and the problem
// (missing, wrong magic, unsupported version, truncated, checksum mismatch).
std::string read_framed_file(const std::string& path, std::string_view magic, uint32_t version);
// The same for a reader of versions oldest … newest: *found is the file's.
std::string read_framed_file(const std::string& path, std::string_view magic, uint32_t oldest, uint32_t newest,
                             uint32_t* found);

}  // namespace es
