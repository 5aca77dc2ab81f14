#pragma once
// A fixed-capacity FIFO of transitions, stored as one column per slot (struct of arrays). Memory is reserved once
// at construction; once full, each add overwrites the oldest slots. Not thread-safe: the owner serializes access.

#include <cstdint>
#include <span>

#include "common/binary_io.h"
#include "common/transition.h"

namespace es {

class RingBuffer {
 public:
  RingBuffer(int obs_dim, int act_dim, int64_t capacity);

  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  int64_t capacity() const { return capacity_; }
  int64_t size() const { return size_; }
  // Transitions ever added, including those since overwritten.
  int64_t total_added() const { return total_added_; }

  // Appends a batch; throws std::invalid_argument (with validate()'s message) on a malformed batch, storing nothing.
  void add(const TransitionBatch& batch);
  // Copies the slots at `indices` (each < size(), 0 = oldest stored) into *out, resizing it if needed.
  void gather(std::span<const int64_t> indices, TransitionBatch* out) const;

  // Contents and counters, oldest first; load() refuses a snapshot of other dimensions or a larger content.
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  int64_t slot(int64_t index) const { return (head_ + capacity_ - size_ + index) % capacity_; }

  int obs_dim_, act_dim_;
  int64_t capacity_;
  int64_t head_ = 0;  // next slot to write
  int64_t size_ = 0;
  int64_t total_added_ = 0;
  TransitionBatch data_;  // capacity_ columns
};

}  // namespace es
