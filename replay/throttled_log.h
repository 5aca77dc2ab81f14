#pragma once
// Warnings about what peers send, rate-limited per kind: at most `burst` lines per kind per window are logged, the
// rest are counted and summarised in one line when the window ends, so a peer flooding garbage is reported without
// flooding the log. Not thread-safe.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/logger.h>

namespace es {

class ThrottledLog {
 public:
  // kind_names[k] names kind k in the summaries.
  ThrottledLog(std::shared_ptr<spdlog::logger> log, std::vector<std::string> kind_names, int burst = 5,
               std::chrono::steady_clock::duration window = std::chrono::seconds(10));

  void warn(size_t kind, const std::string& line);
  // Logs the summary of every window that has ended with suppressed lines; call it now and then, so the summary
  // of a flood that stopped is not left unsaid.
  void tick();

 private:
  struct Window {
    std::chrono::steady_clock::time_point start;
    int logged = 0;
    uint64_t suppressed = 0;
  };
  void roll(size_t kind, std::chrono::steady_clock::time_point now);

  std::shared_ptr<spdlog::logger> log_;
  std::vector<std::string> names_;
  int burst_;
  std::chrono::steady_clock::duration window_;
  std::vector<Window> windows_;
};

// Peer ids and routing ids come from the network: printable ASCII is shown as is, anything else as \xNN, cut to a
// sane length, so a hostile id cannot garble the log.
std::string printable(const std::string& id);

}  // namespace es
