#pragma once
// Little-endian binary helpers and the one on-disk frame every es-rl file uses (checkpoints, replay snapshots):
//   magic (8 bytes) | format version (u32) | payload size (u64) | payload CRC32 (u32) | payload
// A frame is written to a temporary file, flushed and renamed, so a reader sees either the old file or the whole
// new one; a torn or corrupted file fails its size or checksum and is refused. Payloads stream between the file
// and their owners (a full Humanoid replay is 3 GB): neither side holds a copy of one in memory.

#include <cstdint>
#include <functional>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

namespace es {

// CRC-32 as zlib computes it (the IEEE polynomial); seed: the CRC of the bytes before these, to continue it.
uint32_t crc32(const void* data, size_t size, uint32_t seed = 0);
// CRC-32C (Castagnoli, as iSCSI and ext4 take it), with the CPU's instruction for it where there is one (SSE 4.2,
// checked at run time; ARMv8's CRC extension): the replay journal's checksum, taken on every stored batch. seed as
// for crc32.
uint32_t crc32c(const void* data, size_t size, uint32_t seed = 0);
// The same by table, as crc32c computes it where the CPU has no such instruction: named so that tests hold the two
// to the same answers.
uint32_t crc32c_by_table(const void* data, size_t size, uint32_t seed = 0);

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
// when the write fails (a full disk), leaving path as it was and removing what it had written beside it.
void write_file_whole(const std::string& path, const std::function<void(std::ostream&)>& write);
// The same for a writer of its own (HDF5's): `write` creates the file it is given, path + ".tmp", throwing on any
// failure; it is then put in path's place (replace_file), or, after a failure, removed (on a full disk it holds
// the space that is missing).
void write_beside(const std::string& path, const std::function<void(const std::string& tmp)>& write);
// Writes one frame to path, atomically (write_file_whole): what write_payload puts through its writer goes to the
// file as it comes, its CRC taken on the way, and the header's size and CRC are filled in after it.
void write_framed_file(const std::string& path, std::string_view magic, uint32_t version,
                       const std::function<void(BinaryWriter&)>& write_payload);
// Reads a frame of format versions oldest … newest: read_payload reads the payload, as it comes from the file,
// through a reader named after path, and is given the file's version; it must read the payload to its end. Throws
// std::runtime_error naming the path and the problem: missing, wrong magic, unsupported version, truncated, bytes
// left over, checksum mismatch. A payload that fails its checksum is refused as corrupt even where read_payload
// threw first (what it read was not what was written), so a caller builds its state aside and keeps it only once
// this returns.
void read_framed_file(const std::string& path, std::string_view magic, uint32_t oldest, uint32_t newest,
                      const std::function<void(BinaryReader&, uint32_t version)>& read_payload);

}  // namespace es
