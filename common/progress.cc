#include "common/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace es {

ProgressLine::ProgressLine(int64_t total_steps)
    : total_(total_steps), tty_(::isatty(STDERR_FILENO) != 0), last_(std::chrono::steady_clock::now()) {}

void ProgressLine::update(int64_t steps, double last_return, double last_eval, double steps_per_s) {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < (tty_ ? std::chrono::milliseconds(250) : std::chrono::milliseconds(30000))) return;
  last_ = now;
  const double eta_s = steps_per_s > 0 ? static_cast<double>(total_ - steps) / steps_per_s : 0.0;
  const int eta_min = static_cast<int>(eta_s / 60);
  std::fprintf(stderr, "%s[%lld/%lld %5.1f%%] return %.1f | eval %.1f | %.0f steps/s | ETA %dh%02dm%s",
               tty_ ? "\r\033[K" : "", static_cast<long long>(steps), static_cast<long long>(total_),
               100.0 * static_cast<double>(steps) / static_cast<double>(total_), last_return, last_eval, steps_per_s,
               eta_min / 60, eta_min % 60, tty_ ? "" : "\n");
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressLine::finish() {
  if (tty_ && drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace es
