#include "actor/patient_wait.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace es {

void wait_patiently(const std::function<bool()>& ready, const std::string& what, double timeout_s,
                    const std::atomic<bool>& stop, spdlog::logger& log) {
  const auto start = std::chrono::steady_clock::now();
  double next_note_s = 1;
  while (!stop.load(std::memory_order_relaxed) && !ready()) {
    const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (timeout_s > 0 && waited_s >= timeout_s)
      throw std::runtime_error("gave up waiting for " + what + " after " + std::to_string(static_cast<int>(timeout_s)) +
                               " s (--connect-timeout)");
    if (waited_s >= next_note_s) {
      log.info("waiting for {} ({:.0f} s so far)", what, waited_s);
      next_note_s = std::max(30.0, 2 * next_note_s);
    }
  }
}

}  // namespace es
