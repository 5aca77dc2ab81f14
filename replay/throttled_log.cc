#include "replay/throttled_log.h"

#include <cstdio>

namespace es {

ThrottledLog::ThrottledLog(std::shared_ptr<spdlog::logger> log, std::vector<std::string> kind_names, int burst,
                           std::chrono::steady_clock::duration window)
    : log_(std::move(log)), names_(std::move(kind_names)), burst_(burst), window_(window), windows_(names_.size()) {}

void ThrottledLog::warn(size_t kind, const std::string& line) {
  roll(kind, std::chrono::steady_clock::now());
  Window& w = windows_[kind];
  if (w.logged < burst_) {
    ++w.logged;
    log_->warn("{}", line);
  } else {
    ++w.suppressed;
  }
}

void ThrottledLog::tick() {
  const auto now = std::chrono::steady_clock::now();
  for (size_t k = 0; k < windows_.size(); ++k) roll(k, now);
}

void ThrottledLog::roll(size_t kind, std::chrono::steady_clock::time_point now) {
  Window& w = windows_[kind];
  if (now - w.start < window_) return;
  if (w.suppressed > 0)
    log_->warn("{} more '{}' warnings in the last {:.0f} s were not logged", w.suppressed, names_[kind],
               std::chrono::duration<double>(now - w.start).count());
  w = Window{.start = now};
}

std::string printable(const std::string& id) {
  constexpr size_t kMaxShown = 64;
  std::string out;
  for (size_t i = 0; i < id.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(id[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (id.size() > kMaxShown) out += "...";
  return out;
}

}  // namespace es
