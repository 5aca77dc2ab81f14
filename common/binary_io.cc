#include "common/binary_io.h"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#if defined(__x86_64__)
#include <nmmintrin.h>
#elif defined(__ARM_FEATURE_CRC32)
#include <arm_acle.h>
#endif

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace es {
namespace {

constexpr size_t kMagicSize = 8;

// Passes writes on to another buffer, counting them and taking their CRC.
class ChecksummingOutBuf : public std::streambuf {
 public:
  explicit ChecksummingOutBuf(std::streambuf* to) : to_(to) {}
  uint64_t size() const { return size_; }
  uint32_t crc() const { return crc_; }

 protected:
  std::streamsize xsputn(const char* data, std::streamsize n) override {
    const std::streamsize put = to_->sputn(data, n);
    crc_ = crc32(data, static_cast<size_t>(put), crc_);
    size_ += static_cast<uint64_t>(put);
    return put;
  }
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    const char ch = traits_type::to_char_type(c);
    return xsputn(&ch, 1) == 1 ? c : traits_type::eof();
  }

 private:
  std::streambuf* to_;
  uint64_t size_ = 0;
  uint32_t crc_ = 0;
};

// Reads at most `limit` bytes of another buffer, taking their CRC. Large reads go straight into the reader's
// memory; only small ones pass through a buffer of its own.
class ChecksummingInBuf : public std::streambuf {
 public:
  ChecksummingInBuf(std::streambuf* from, uint64_t limit) : from_(from), unread_(limit) {}
  uint32_t crc() const { return crc_; }
  // Bytes of the limit not yet read by the reader.
  uint64_t left() const { return unread_ + static_cast<uint64_t>(egptr() - gptr()); }
  // Reads the rest (for its CRC); left() is then 0 unless the file ended first.
  void drain() {
    setg(buffer_, buffer_, buffer_);
    while (unread_ > 0 && fill() > 0) setg(buffer_, buffer_, buffer_);
  }

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    return fill() > 0 ? traits_type::to_int_type(*gptr()) : traits_type::eof();
  }
  std::streamsize xsgetn(char* data, std::streamsize n) override {
    const std::streamsize buffered = std::min<std::streamsize>(n, egptr() - gptr());
    // Before the first fill the get area is null, and memcpy from null is undefined even for 0 bytes.
    if (buffered > 0) std::memcpy(data, gptr(), static_cast<size_t>(buffered));
    gbump(static_cast<int>(buffered));
    const auto wanted = static_cast<std::streamsize>(std::min<uint64_t>(static_cast<uint64_t>(n - buffered), unread_));
    const std::streamsize direct = wanted > 0 ? from_->sgetn(data + buffered, wanted) : 0;
    crc_ = crc32(data + buffered, static_cast<size_t>(direct), crc_);
    unread_ -= static_cast<uint64_t>(direct);
    return buffered + direct;
  }

 private:
  std::streamsize fill() {
    const auto want = static_cast<std::streamsize>(std::min<uint64_t>(sizeof buffer_, unread_));
    const std::streamsize got = want > 0 ? from_->sgetn(buffer_, want) : 0;
    crc_ = crc32(buffer_, static_cast<size_t>(got), crc_);
    unread_ -= static_cast<uint64_t>(got);
    setg(buffer_, buffer_, buffer_ + got);
    return got;
  }

  std::streambuf* from_;
  uint64_t unread_;  // bytes of the limit not yet taken from `from_`
  uint32_t crc_ = 0;
  char buffer_[1 << 16];
};

std::string padded_magic(std::string_view magic) {
  if (magic.size() > kMagicSize) throw std::logic_error("frame magic longer than 8 bytes");
  std::string m(magic);
  m.resize(kMagicSize, '\0');
  return m;
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t seed) {
  // zlib's, for its speed (2.1 GB/s here, a byte-wise table 0.44): a snapshot of a full Humanoid replay is 3 GB.
  if (size == 0) return seed;  // zlib answers a null pointer (an empty vector's) with its initial value, 0
  return static_cast<uint32_t>(::crc32_z(seed, static_cast<const Bytef*>(data), size));
}

namespace {

constexpr uint32_t kCastagnoliReflected = 0x82F63B78u;

constexpr std::array<uint32_t, 256> kCrc32cTable = [] {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c >> 1) ^ (kCastagnoliReflected & (0u - (c & 1u)));
    table[i] = c;
  }
  return table;
}();

#if defined(__x86_64__)
// 8 bytes per instruction: 0.21 us for a 1.9 KB journal record here, 21x the table's rate.
__attribute__((target("sse4.2"))) uint32_t crc32c_sse42(const unsigned char* p, size_t size, uint32_t seed) {
  uint64_t c = ~seed;
  for (; size >= 8; size -= 8, p += 8) {
    uint64_t word;
    std::memcpy(&word, p, sizeof word);
    c = _mm_crc32_u64(c, word);
  }
  auto c32 = static_cast<uint32_t>(c);
  for (; size > 0; --size, ++p) c32 = _mm_crc32_u8(c32, *p);
  return ~c32;
}
const bool kHaveSse42 = __builtin_cpu_supports("sse4.2");
#endif

}  // namespace

uint32_t crc32c_by_table(const void* data, size_t size, uint32_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint32_t c = ~seed;
  for (size_t i = 0; i < size; ++i) c = kCrc32cTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return ~c;
}

uint32_t crc32c(const void* data, size_t size, uint32_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
#if defined(__x86_64__)
  return kHaveSse42 ? crc32c_sse42(p, size, seed) : crc32c_by_table(p, size, seed);
#elif defined(__ARM_FEATURE_CRC32)
  uint32_t c = ~seed;
  for (; size >= 8; size -= 8, p += 8) {
    uint64_t word;
    std::memcpy(&word, p, sizeof word);
    c = __crc32cd(c, word);
  }
  for (; size > 0; --size, ++p) c = __crc32cb(c, *p);
  return ~c;
#else
  return crc32c_by_table(p, size, seed);
#endif
}

std::string BinaryReader::string(const char* what, size_t max_size) {
  const auto size = pod<uint64_t>(what);
  if (size > max_size) fail(std::string(what) + " claims " + std::to_string(size) + " bytes, over the limit");
  std::string s(size, '\0');
  bytes(s.data(), size, what);
  return s;
}

void write_beside(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  const std::string tmp = path + ".tmp";
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  replace_file(tmp, path);
}

void write_file_whole(const std::string& path, const std::function<void(std::ostream&)>& write) {
  write_beside(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot open " + tmp + " for writing: " + std::strerror(errno));
    try {
      write(out);
    } catch (const std::runtime_error& e) {  // a part's writer, which knows its part but not the file
      throw std::runtime_error(path + ": " + e.what());
    }
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed (disk full?)");
  });
}

void write_framed_file(const std::string& path, std::string_view magic, uint32_t version,
                       const std::function<void(BinaryWriter&)>& write_payload) {
  write_file_whole(path, [&](std::ostream& out) {
    BinaryWriter header(out);
    header.bytes(padded_magic(magic).data(), kMagicSize);
    header.pod<uint32_t>(version);
    const std::streampos size_at = out.tellp();
    header.pod<uint64_t>(0);  // size and CRC, filled in once the payload is through
    header.pod<uint32_t>(0);
    ChecksummingOutBuf counted(out.rdbuf());
    std::ostream payload(&counted);
    BinaryWriter w(payload);
    write_payload(w);
    if (!payload) {
      out.setstate(std::ios::badbit);  // write_file_whole says the write failed
      return;
    }
    out.seekp(size_at);
    header.pod<uint64_t>(counted.size());
    header.pod<uint32_t>(counted.crc());
  });
}

void replace_file(const std::string& tmp, const std::string& path) {
  // fsync before rename: otherwise a power cut can leave the new name pointing at unwritten blocks. A failed
  // fsync (blocks the disk could not take after all) must not replace the file that is still whole.
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    std::filesystem::remove(tmp);
    throw std::runtime_error(path + ": cannot sync " + tmp + " to disk: " + why);
  }
  ::close(fd);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename " + tmp + " to it: " + ec.message());
  // And the directory, so that the rename itself survives a power cut.
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const int dir_fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

void read_framed_file(const std::string& path, std::string_view magic, uint32_t oldest, uint32_t newest,
                      const std::function<void(BinaryReader&, uint32_t version)>& read_payload) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  BinaryReader header(in, path);
  std::string got_magic(kMagicSize, '\0');
  header.bytes(got_magic.data(), kMagicSize, "magic");
  if (got_magic != padded_magic(magic)) header.fail("not a " + std::string(magic) + " file (wrong magic bytes)");
  const auto got_version = header.pod<uint32_t>("format version");
  if (got_version < oldest || got_version > newest)
    header.fail("format version " + std::to_string(got_version) + ", this build reads version " +
                (oldest == newest ? std::to_string(newest) : std::to_string(oldest) + " to " + std::to_string(newest)));
  const auto size = header.pod<uint64_t>("payload size");
  const auto crc = header.pod<uint32_t>("checksum");
  const auto file_size = std::filesystem::file_size(path);
  if (size > file_size)
    header.fail("truncated: header promises " + std::to_string(size) + " payload bytes, file has " +
                std::to_string(file_size));
  ChecksummingInBuf limited(in.rdbuf(), size);
  std::istream payload(&limited);
  BinaryReader r(payload, path);
  const auto corrupt = [&] {
    limited.drain();
    return limited.left() == 0 && limited.crc() != crc;
  };
  try {
    read_payload(r, got_version);
  } catch (const std::exception&) {
    if (corrupt()) header.fail("checksum mismatch: the file is corrupt");
    throw;
  }
  const uint64_t left = limited.left();
  if (corrupt()) header.fail("checksum mismatch: the file is corrupt");
  if (left > 0) header.fail(std::to_string(left) + " bytes left over after the payload");
}

}  // namespace es
