#pragma once
// What the C++ bench binaries share: a timed loop sized to a wall-clock budget, and results as one JSON object
// per line (bench/perf.py reads them and takes the medians). Nothing here is ever run by the test suite.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace es::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Seconds n calls of fn take; the clock is read around the loop only, never inside it.
template <class F>
double time_loop(F& fn, int64_t n) {
  const auto start = Clock::now();
  for (int64_t i = 0; i < n; ++i) fn();
  return seconds_since(start);
}

// The warm-up of a timed loop (first-touch page faults, caches, branch predictors), which also finds how many
// calls take about `seconds`: n doubles until a run takes a fifth of the budget.
template <class F>
int64_t calibrate(F& fn, double seconds) {
  int64_t n = 1;
  double elapsed = time_loop(fn, n);
  while (elapsed < 0.2 * seconds) {
    n *= 2;
    elapsed = time_loop(fn, n);
  }
  const auto sized = static_cast<int64_t>(seconds * static_cast<double>(n) / elapsed);
  return sized > 2 ? sized : 2;
}

// One JSON object, printed as a line: JsonLine().add("case", name).add("updates_per_s", rate).print().
// Keys and string values are plain ASCII here, so only quotes and backslashes need escaping.
class JsonLine {
 public:
  JsonLine& add(const char* key, const std::string& value) {
    std::string escaped;
    for (char c : value) {
      if (c == '"' || c == '\\') escaped += '\\';
      escaped += c;
    }
    return raw(key, '"' + escaped + '"');
  }
  JsonLine& add(const char* key, const char* value) { return add(key, std::string(value)); }
  JsonLine& add(const char* key, double value) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", value);
    return raw(key, buf);
  }
  JsonLine& add(const char* key, int64_t value) { return raw(key, std::to_string(value)); }
  JsonLine& add(const char* key, int value) { return raw(key, std::to_string(value)); }
  void print() const {
    std::printf("{%s}\n", body_.c_str());
    std::fflush(stdout);
  }

 private:
  JsonLine& raw(const char* key, const std::string& value) {
    if (!body_.empty()) body_ += ", ";
    body_ += '"';
    body_ += key;
    body_ += "\": ";
    body_ += value;
    return *this;
  }
  std::string body_;
};

}  // namespace es::bench
