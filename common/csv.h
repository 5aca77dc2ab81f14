#pragma once
// Append-only CSV metrics files (eval.csv, train.csv, fleet.csv). Each row is flushed as written, so a run that
// dies keeps every row it reported. Numbers are printed with enough digits to round-trip a float exactly, so two
// runs of one seed produce byte-identical files (wall-time columns aside).

#include <cstdio>
#include <initializer_list>
#include <string>
#include <vector>

namespace es {

class CsvWriter {
 public:
  // Creates path with the header, or — with append and an existing file whose header matches — appends to it.
  // Throws std::runtime_error on an I/O error or a header mismatch.
  CsvWriter(const std::string& path, std::vector<std::string> columns, bool append);
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // One value per column, in header order.
  void row(std::initializer_list<double> values);

 private:
  std::string path_;
  size_t columns_;
  std::FILE* file_ = nullptr;
};

}  // namespace es
