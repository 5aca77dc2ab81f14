#include "replay/refusals.h"

#include <cstdio>

namespace es {

const char* name(Refusal reason) {
  switch (reason) {
    case Refusal::kFraming: return "framing";
    case Refusal::kOversized: return "oversized";
    case Refusal::kUnparsable: return "unparsable";
    case Refusal::kWrongBody: return "wrong_body";
    case Refusal::kNoHello: return "no_hello";
    case Refusal::kIncompatible: return "incompatible";
    case Refusal::kBadBatch: return "bad_batch";
    case Refusal::kOutOfOrder: return "out_of_order";
    case Refusal::kWindowFull: return "window_full";
    case Refusal::kBadRequest: return "bad_request";
    case Refusal::kQueueFull: return "queue_full";
  }
  return "unknown";
}

RefusalLog::RefusalLog(std::shared_ptr<spdlog::logger> log, int burst, std::chrono::steady_clock::duration window)
    : log_(std::move(log)), burst_(burst), window_(window) {}

void RefusalLog::log(Refusal reason, const char* socket, const std::string& peer, const std::string& detail) {
  const auto i = static_cast<size_t>(reason);
  roll(i, std::chrono::steady_clock::now());
  Window& w = windows_[i];
  if (w.logged < burst_) {
    ++w.logged;
    log_->warn("refused {} message from {} peer '{}': {}", name(reason), socket, printable(peer), detail);
  } else {
    ++w.suppressed;
  }
}

void RefusalLog::tick() {
  const auto now = std::chrono::steady_clock::now();
  for (size_t i = 0; i < windows_.size(); ++i) roll(i, now);
}

void RefusalLog::roll(size_t i, std::chrono::steady_clock::time_point now) {
  Window& w = windows_[i];
  if (now - w.start < window_) return;
  if (w.suppressed > 0)
    log_->warn("refused {} more {} message(s) in the last {:.0f} s without logging them", w.suppressed,
               name(static_cast<Refusal>(i)), std::chrono::duration<double>(now - w.start).count());
  w = Window{.start = now};
}

void RefusalCounts::save(BinaryWriter& w) const {
  w.pod<uint32_t>(kRefusalKinds);
  w.pod<uint64_t>(total);
  for (uint64_t c : by_reason) w.pod<uint64_t>(c);
}

void RefusalCounts::load(BinaryReader& r) {
  const auto kinds = r.pod<uint32_t>("refusal kinds");
  if (kinds != kRefusalKinds)
    r.fail("snapshot counts " + std::to_string(kinds) + " refusal reasons, this build " + std::to_string(kRefusalKinds));
  total = r.pod<uint64_t>("refusals");
  for (uint64_t& c : by_reason) c = r.pod<uint64_t>("refusal count");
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
