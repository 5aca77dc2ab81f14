#include "replay/rate_limiter.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace es {

RateLimiter::RateLimiter(const RateLimiterConfig& config) : config_(config) {
  if (config.min_size_to_sample < 1) throw std::invalid_argument("rate limiter: min size to sample must be at least 1");
  if (!(config.samples_per_insert > 0) || !std::isfinite(config.samples_per_insert))
    throw std::invalid_argument("rate limiter: samples per insert must be positive");
  // Below one sampled transition of tolerance no batch could ever be sampled (max_sample_batch() would be 0).
  if (!(config.error_buffer >= 0.5) || !std::isfinite(config.error_buffer))
    throw std::invalid_argument("rate limiter: error buffer must be at least 0.5 sampled transitions");
}

bool RateLimiter::can_insert(int64_t size) const {
  return size < config_.min_size_to_sample || diff() <= max_diff();
}

bool RateLimiter::can_sample(int64_t size, int64_t batch) const {
  return size >= config_.min_size_to_sample && diff() - static_cast<double>(batch) >= min_diff();
}

int64_t RateLimiter::max_sample_batch() const { return static_cast<int64_t>(2 * config_.error_buffer); }

void RateLimiter::save(BinaryWriter& w) const {
  w.pod<double>(config_.samples_per_insert);
  w.pod<int64_t>(inserts_);
  w.pod<int64_t>(samples_);
}

void RateLimiter::load(BinaryReader& r) {
  const auto saved_spi = r.pod<double>("rate limiter samples_per_insert");
  const auto inserts = r.pod<int64_t>("rate limiter inserts");
  const auto samples = r.pod<int64_t>("rate limiter samples");
  if (!(saved_spi > 0) || !std::isfinite(saved_spi) || inserts < 0 || samples < 0)
    r.fail("rate limiter counters are invalid (samples_per_insert " + std::to_string(saved_spi) + ", inserts " +
           std::to_string(inserts) + ", samples " + std::to_string(samples) + ")");
  const double saved_diff = static_cast<double>(inserts) * saved_spi - static_cast<double>(samples);
  inserts_ = inserts;
  samples_ = static_cast<int64_t>(std::llround(static_cast<double>(inserts) * config_.samples_per_insert - saved_diff));
}

}  // namespace es
