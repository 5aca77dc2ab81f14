#pragma once
// CRC-32 (IEEE 802.3, the zlib/PNG variant) for checkpoint integrity checks.

#include <cstddef>
#include <cstdint>

namespace es::nn {

// CRC of size bytes at data. Passing a previous result as seed continues it, so
// crc32(b, nb, crc32(a, na)) equals the CRC of a followed by b.
uint32_t crc32(const void* data, size_t size, uint32_t seed = 0);

}  // namespace es::nn
