#include "replay/ring_buffer.h"

#include <stdexcept>
#include <string>

namespace es {

RingBuffer::RingBuffer(int obs_dim, int act_dim, int64_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(capacity) {
  if (obs_dim <= 0 || act_dim <= 0 || capacity <= 0)
    throw std::invalid_argument("ring buffer: dimensions and capacity must be positive");
  data_.resize(obs_dim, act_dim, capacity);
}

void RingBuffer::add(const TransitionBatch& batch) {
  if (const std::string error = validate(batch, obs_dim_, act_dim_); !error.empty())
    throw std::invalid_argument("transition batch refused: " + error);
  for (Eigen::Index i = 0; i < batch.size(); ++i) {
    data_.obs.col(head_) = batch.obs.col(i);
    data_.action.col(head_) = batch.action.col(i);
    data_.reward(head_) = batch.reward(i);
    data_.next_obs.col(head_) = batch.next_obs.col(i);
    data_.terminated(head_) = batch.terminated(i);
    data_.truncated(head_) = batch.truncated(i);
    head_ = (head_ + 1) % capacity_;
  }
  size_ = std::min(capacity_, size_ + batch.size());
  total_added_ += batch.size();
}

void RingBuffer::gather(std::span<const int64_t> indices, TransitionBatch* out) const {
  const auto n = static_cast<Eigen::Index>(indices.size());
  out->resize(obs_dim_, act_dim_, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int64_t s = slot(indices[i]);
    out->obs.col(i) = data_.obs.col(s);
    out->action.col(i) = data_.action.col(s);
    out->reward(i) = data_.reward(s);
    out->next_obs.col(i) = data_.next_obs.col(s);
    out->terminated(i) = data_.terminated(s);
    out->truncated(i) = data_.truncated(s);
  }
}

void RingBuffer::save(BinaryWriter& w) const {
  w.pod<int32_t>(obs_dim_);
  w.pod<int32_t>(act_dim_);
  w.pod<int64_t>(size_);
  w.pod<int64_t>(total_added_);
  // Oldest first: each field is written as at most two contiguous runs of the ring.
  const int64_t start = slot(0);
  const int64_t first_run = std::min(size_, capacity_ - start);
  auto write_field = [&](const auto& m) {
    const size_t col_bytes = sizeof(float) * static_cast<size_t>(m.rows());
    w.bytes(m.data() + start * m.rows(), col_bytes * static_cast<size_t>(first_run));
    w.bytes(m.data(), col_bytes * static_cast<size_t>(size_ - first_run));
  };
  write_field(data_.obs);
  write_field(data_.action);
  write_field(data_.reward);
  write_field(data_.next_obs);
  write_field(data_.terminated);
  write_field(data_.truncated);
}

void RingBuffer::load(BinaryReader& r) {
  const auto obs_dim = r.pod<int32_t>("obs_dim");
  const auto act_dim = r.pod<int32_t>("act_dim");
  if (obs_dim != obs_dim_ || act_dim != act_dim_)
    r.fail("replay snapshot holds obs " + std::to_string(obs_dim) + " / act " + std::to_string(act_dim) +
           ", this buffer is obs " + std::to_string(obs_dim_) + " / act " + std::to_string(act_dim_));
  const auto size = r.pod<int64_t>("size");
  const auto total = r.pod<int64_t>("total_added");
  if (size < 0 || size > capacity_ || total < size)
    r.fail("replay snapshot holds " + std::to_string(size) + " transitions; capacity is " + std::to_string(capacity_));
  // The snapshot is oldest first, so it is laid down from slot 0 in one run per field.
  auto read_cols = [&](auto& m, const char* what) {
    r.bytes(m.data(), sizeof(float) * static_cast<size_t>(size * m.rows()), what);
  };
  read_cols(data_.obs, "obs");
  read_cols(data_.action, "action");
  read_cols(data_.reward, "reward");
  read_cols(data_.next_obs, "next_obs");
  read_cols(data_.terminated, "terminated");
  read_cols(data_.truncated, "truncated");
  size_ = size;
  total_added_ = total;
  head_ = size % capacity_;
}

}  // namespace es
