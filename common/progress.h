#pragma once
// The live progress line on the terminal: redrawn in place on a TTY at most a few times a second, printed as a
// plain line every 30 s otherwise (CI logs, nohup), so it never floods a log.

#include <chrono>
#include <cstdint>
#include <string>

namespace es {

class ProgressLine {
 public:
  explicit ProgressLine(int64_t total_steps);
  // Redraws if enough time has passed since the last draw.
  void update(int64_t steps, double last_return, double last_eval, double steps_per_s);
  // Ends the line (so the next log message starts on a fresh one).
  void finish();

 private:
  int64_t total_;
  bool tty_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace es
