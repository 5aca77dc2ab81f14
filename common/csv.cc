#include "common/csv.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace es {

CsvWriter::CsvWriter(const std::string& path, std::vector<std::string> columns, bool append)
    : path_(path), columns_(columns.size()) {
  std::string header;
  for (size_t i = 0; i < columns.size(); ++i) header += (i ? "," : "") + columns[i];
  const bool resume = append && std::filesystem::exists(path);
  if (resume) {
    std::ifstream in(path);
    std::string existing;
    std::getline(in, existing);
    if (existing != header)
      throw std::runtime_error(path + ": header '" + existing + "' differs from this build's '" + header + "'");
  }
  file_ = std::fopen(path.c_str(), resume ? "a" : "w");
  if (!file_) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  if (!resume) {
    std::fprintf(file_, "%s\n", header.c_str());
    std::fflush(file_);
  }
}

CsvWriter::~CsvWriter() {
  if (file_) std::fclose(file_);
}

void CsvWriter::row(std::initializer_list<double> values) {
  if (values.size() != columns_)
    throw std::logic_error(path_ + ": row of " + std::to_string(values.size()) + " values for " +
                           std::to_string(columns_) + " columns");
  size_t i = 0;
  for (double v : values) {
    const char* sep = i++ ? "," : "";
    // Integers print as integers; others with 9 significant digits (exact for float32 values).
    if (std::isfinite(v) && v == std::round(v) && std::fabs(v) < 1e15)
      std::fprintf(file_, "%s%.0f", sep, v);
    else
      std::fprintf(file_, "%s%.9g", sep, v);
  }
  std::fprintf(file_, "\n");
  std::fflush(file_);
  if (std::ferror(file_)) throw std::runtime_error(path_ + ": write failed");
}

}  // namespace es
