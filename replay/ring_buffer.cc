#include "replay/ring_buffer.h"

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace es {

namespace {

// Asks for transparent huge pages under a field's storage: a large buffer then takes a page fault per 2 MiB
// instead of per 4 KiB as it fills, and random sampling misses the TLB far less. Only whole 2 MiB pages inside the
// allocation are advised; a small buffer is left as it is.
void advise_huge_pages(Matrix& m) {
#ifdef MADV_HUGEPAGE
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const auto begin = reinterpret_cast<uintptr_t>(m.data());
  const uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t last = (begin + sizeof(float) * static_cast<size_t>(m.size())) & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // advice: failure is fine
#endif
}

// Copies column `from` of src to column `to` of dst.
void copy_column(const Matrix& src, Eigen::Index from, Matrix& dst, Eigen::Index to) {
  std::copy_n(src.data() + from * src.rows(), src.rows(), dst.data() + to * dst.rows());
}

}  // namespace

RingBuffer::RingBuffer(int obs_dim, int act_dim, int64_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(capacity) {
  if (obs_dim <= 0 || act_dim <= 0 || capacity <= 0)
    throw std::invalid_argument("ring buffer: dimensions and capacity must be positive");
  data_.resize(obs_dim, act_dim, capacity);
  for (Matrix* m : fields(data_)) advise_huge_pages(*m);
}

void RingBuffer::add(const TransitionBatch& batch) {
  if (const std::string error = validate(batch, obs_dim_, act_dim_); !error.empty())
    throw std::invalid_argument("transition batch refused: " + error);
  const int64_t n = batch.size();
  // Of a batch larger than the ring only the newest capacity_ transitions would survive: the rest are skipped.
  const int64_t skip = std::max<int64_t>(0, n - capacity_);
  const int64_t start = (head_ + skip) % capacity_;
  const int64_t first_run = std::min(n - skip, capacity_ - start);  // up to the end of the ring, then from slot 0
  const auto src = fields(batch);
  const auto dst = fields(data_);
  for (size_t f = 0; f < src.size(); ++f) {
    const Eigen::Index rows = src[f]->rows();
    const float* from = src[f]->data() + skip * rows;
    std::copy_n(from, first_run * rows, dst[f]->data() + start * rows);
    std::copy_n(from + first_run * rows, (n - skip - first_run) * rows, dst[f]->data());
  }
  head_ = (head_ + n) % capacity_;
  size_ = std::min(capacity_, size_ + n);
  total_added_ += n;
}

void RingBuffer::gather(std::span<const int64_t> indices, TransitionBatch* out) const {
  const auto n = static_cast<Eigen::Index>(indices.size());
  out->resize(obs_dim_, act_dim_, n);
  const int64_t oldest = slot(0);
  const auto slot_of = [&](Eigen::Index i) {
    const int64_t s = oldest + indices[i];
    return s >= capacity_ ? s - capacity_ : s;
  };
  // Random slots of a large buffer are cache misses: the lines of the transition kPrefetch ahead are requested
  // while this one is copied, so the misses overlap instead of coming one after another.
  constexpr Eigen::Index kPrefetch = 8;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (i + kPrefetch < n) {
      const int64_t p = slot_of(i + kPrefetch);
      for (const Matrix* m : fields(data_)) {
        const float* col = m->data() + p * m->rows();
        __builtin_prefetch(col);
        __builtin_prefetch(col + m->rows() - 1);
      }
    }
    const int64_t s = slot_of(i);
    copy_column(data_.obs, s, out->obs, i);
    copy_column(data_.action, s, out->action, i);
    out->reward(i) = data_.reward(s);
    copy_column(data_.next_obs, s, out->next_obs, i);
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
  for (const Matrix* m : fields(data_)) write_field(*m);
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
