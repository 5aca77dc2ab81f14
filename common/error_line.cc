#include "common/error_line.h"

#include <algorithm>
#include <cstdio>
#include <regex>

namespace es {

void print_error(const std::string& program, const std::string& what) {
  std::string line(what);
  std::replace(line.begin(), line.end(), '\n', ' ');
  static const std::regex repeated(R"((-[-\w]+): At Most 1 required but received (\d+))");
  line = std::regex_replace(line, repeated, "$1 is given $2 times; give it once");
  std::fprintf(stderr, "%s: error: %s\n", program.c_str(), line.c_str());
}

}  // namespace es
