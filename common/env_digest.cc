#include "common/env_digest.h"

#include <cstdio>

namespace es {

std::string digest_hex(uint32_t digest) {
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08x", digest);
  return hex;
}

std::string env_change(const std::string& what, uint32_t saved, uint32_t current) {
  return what + " comes from an env of digest " + digest_hex(saved) + ", this process's has " + digest_hex(current) +
         " (" + std::string(kEnvChangeCauses) + ")";
}

}  // namespace es
