#pragma once
// Editing a framed file (common/binary_io.h) behind its writer's back, for tests of old versions and damaged
// files: the header, as docs/architecture.md lays it out, is magic 8, version 4, payload size 8, CRC 4 bytes.

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "common/binary_io.h"

namespace es::test {

constexpr size_t kFrameHeaderBytes = 24;

inline std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Writes `file` (a framed file's bytes, its payload edited) to path with the header made to match it: the given
// format version, the payload's size and its CRC.
inline void write_reframed(const std::string& path, std::string file, uint32_t version) {
  const uint64_t size = file.size() - kFrameHeaderBytes;
  const uint32_t crc = crc32(file.data() + kFrameHeaderBytes, size);
  std::memcpy(file.data() + 8, &version, 4);
  std::memcpy(file.data() + 12, &size, 8);
  std::memcpy(file.data() + 20, &crc, 4);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << file;
}

}  // namespace es::test
