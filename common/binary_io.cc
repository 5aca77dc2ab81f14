#include "common/binary_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace es {
namespace {

constexpr size_t kMagicSize = 8;

std::array<uint32_t, 256> make_crc_table() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

std::string padded_magic(std::string_view magic) {
  if (magic.size() > kMagicSize) throw std::logic_error("frame magic longer than 8 bytes");
  std::string m(magic);
  m.resize(kMagicSize, '\0');
  return m;
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t seed) {
  static const std::array<uint32_t, 256> table = make_crc_table();
  uint32_t c = ~seed;
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return ~c;
}

std::string BinaryReader::string(const char* what, size_t max_size) {
  const auto size = pod<uint64_t>(what);
  if (size > max_size) fail(std::string(what) + " claims " + std::to_string(size) + " bytes, over the limit");
  std::string s(size, '\0');
  bytes(s.data(), size, what);
  return s;
}

void write_file_whole(const std::string& path, const std::function<void(std::ostream&)>& write) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot open " + tmp + " for writing: " + std::strerror(errno));
    write(out);
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed (disk full?)");
  }
  replace_file(tmp, path);
}

void write_framed_file(const std::string& path, std::string_view magic, uint32_t version, std::string_view payload) {
  write_file_whole(path, [&](std::ostream& out) {
    BinaryWriter w(out);
    w.bytes(padded_magic(magic).data(), kMagicSize);
    w.pod<uint32_t>(version);
    w.pod<uint64_t>(payload.size());
    w.pod<uint32_t>(crc32(payload.data(), payload.size()));
    w.bytes(payload.data(), payload.size());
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

std::string read_framed_file(const std::string& path, std::string_view magic, uint32_t version) {
  uint32_t found = 0;
  return read_framed_file(path, magic, version, version, &found);
}

std::string read_framed_file(const std::string& path, std::string_view magic, uint32_t oldest, uint32_t newest,
                             uint32_t* found) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  BinaryReader r(in, path);
  std::string got_magic(kMagicSize, '\0');
  r.bytes(got_magic.data(), kMagicSize, "magic");
  if (got_magic != padded_magic(magic))
    r.fail("not a " + std::string(magic) + " file (wrong magic bytes)");
  const auto got_version = r.pod<uint32_t>("format version");
  if (got_version < oldest || got_version > newest)
    r.fail("format version " + std::to_string(got_version) + ", this build reads version " +
           (oldest == newest ? std::to_string(newest) : std::to_string(oldest) + " to " + std::to_string(newest)));
  *found = got_version;
  const auto size = r.pod<uint64_t>("payload size");
  const auto crc = r.pod<uint32_t>("checksum");
  const auto file_size = std::filesystem::file_size(path);
  if (size > file_size)
    r.fail("truncated: header promises " + std::to_string(size) + " payload bytes, file has " +
           std::to_string(file_size));
  std::string payload(size, '\0');
  r.bytes(payload.data(), size, "payload");
  if (crc32(payload.data(), payload.size()) != crc) r.fail("checksum mismatch: the file is corrupt");
  return payload;
}

}  // namespace es
