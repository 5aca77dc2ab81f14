#pragma once
// Little-endian binary fields with a running CRC-32, shared by the checkpoint formats in this folder. Readers
// throw std::runtime_error whose message starts with the format's name, e.g. "checkpoint: truncated stream ...".

#include <bit>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "common/binary_io.h"

namespace es::nn::detail {

// Fields and floats are written as raw host bytes, which is the on-disk little-endian layout only on such hosts.
static_assert(std::endian::native == std::endian::little, "checkpoint formats assume a little-endian host");

class ChecksummedWriter {
 public:
  ChecksummedWriter(std::ostream& os, std::string format) : os_(os), format_(std::move(format)) {}

  void bytes(const void* data, size_t size) {
    os_.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    crc_ = crc32(data, size, crc_);
  }
  template <typename T>
  void field(T value) {
    static_assert(std::is_arithmetic_v<T>);
    bytes(&value, sizeof value);
  }
  // Appends the CRC of everything written so far and checks that the stream took it all.
  void finish() {
    const uint32_t crc = crc_;
    os_.write(reinterpret_cast<const char*>(&crc), sizeof crc);
    os_.flush();
    if (!os_) throw std::runtime_error(format_ + ": write failed");
  }

 private:
  std::ostream& os_;
  std::string format_;
  uint32_t crc_ = 0;
};

class ChecksummedReader {
 public:
  ChecksummedReader(std::istream& is, std::string format) : is_(is), format_(std::move(format)) {}

  void bytes(void* data, size_t size, const char* what) {
    is_.read(static_cast<char*>(data), static_cast<std::streamsize>(size));
    if (static_cast<size_t>(is_.gcount()) != size) fail(std::string("truncated stream while reading ") + what);
    crc_ = crc32(data, size, crc_);
  }
  template <typename T>
  T field(const char* what) {
    static_assert(std::is_arithmetic_v<T>);
    T value;
    bytes(&value, sizeof value, what);
    return value;
  }
  // Reads the stored CRC and compares it with that of everything read so far.
  void verify_checksum() {
    const uint32_t computed = crc_;
    const auto stored = field<uint32_t>("checksum");
    if (stored != computed) fail("checksum mismatch (file is corrupt)");
  }
  [[noreturn]] void fail(const std::string& message) const { throw std::runtime_error(format_ + ": " + message); }

 private:
  std::istream& is_;
  std::string format_;
  uint32_t crc_ = 0;
};

}  // namespace es::nn::detail
