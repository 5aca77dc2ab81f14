#pragma once
// A Reverb-style SampleToInsertRatio limiter: it keeps the learner's sampling and the actors' inserting at a
// fixed ratio, within a tolerance, by saying when each may proceed. It holds counters only; the caller holds
// back whatever is not allowed and asks again later. Not thread-safe: the owner serializes access.
//
// With n_ins transitions inserted and n_smp transitions sampled so far, SPI = samples_per_insert and
// offset = min_size_to_sample * SPI:
//   diff     = n_ins * SPI - n_smp
//   min_diff = offset - error_buffer
//   max_diff = offset + error_buffer
//   an insert (of any count) is allowed iff  size < min_size_to_sample  or  diff <= max_diff
//   a sample of b transitions is allowed iff size >= min_size_to_sample  and  diff - b >= min_diff
// where size is the number of transitions stored now. The offset makes the first min_size_to_sample inserts
// free: sampling starts with diff = offset, in the middle of the window, so the learner neither catches up on
// the warm-up data nor waits for it. In the long run |n_smp - n_ins * SPI + offset| stays within
// error_buffer plus one insert (an insert is checked before it lands, so it may overshoot by count * SPI).
//
// It never deadlocks: if an insert is refused then size >= min_size and diff > max_diff, so any sample of
// b <= max_diff - min_diff = 2 * error_buffer is allowed; if a sample is refused then size < min_size or
// diff < min_diff + b <= max_diff, so an insert is allowed. Hence batch sizes above max_sample_batch() are
// refused outright (they could wait forever).

#include <cstdint>

#include "common/binary_io.h"

namespace es {

struct RateLimiterConfig {
  int64_t min_size_to_sample = 1;   // transitions stored before any sampling
  double samples_per_insert = 256;  // transitions sampled per transition inserted (batch size x updates per step)
  double error_buffer = 256'000;    // tolerance around the ratio, in sampled transitions
};

class RateLimiter {
 public:
  // Throws std::invalid_argument unless min_size_to_sample >= 1, samples_per_insert > 0 and error_buffer >= 0.5.
  explicit RateLimiter(const RateLimiterConfig& config);

  bool can_insert(int64_t size) const;
  bool can_sample(int64_t size, int64_t batch) const;
  void inserted(int64_t count) { inserts_ += count; }
  void sampled(int64_t count) { samples_ += count; }

  // The largest batch can_sample() may ever allow: 2 * error_buffer.
  int64_t max_sample_batch() const;
  double diff() const {
    return static_cast<double>(inserts_) * config_.samples_per_insert - static_cast<double>(samples_);
  }
  double min_diff() const { return offset() - config_.error_buffer; }
  double max_diff() const { return offset() + config_.error_buffer; }
  int64_t inserts() const { return inserts_; }
  int64_t samples() const { return samples_; }
  const RateLimiterConfig& config() const { return config_; }

  // The counters and the samples_per_insert they were counted under. Loading counters saved under another
  // samples_per_insert keeps diff (the balance between the two sides) and applies the new ratio from there on.
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  double offset() const { return static_cast<double>(config_.min_size_to_sample) * config_.samples_per_insert; }

  RateLimiterConfig config_;
  int64_t inserts_ = 0;
  int64_t samples_ = 0;
};

}  // namespace es
