#pragma once
// Adam over one flat parameter buffer, plus Polyak averaging for target networks.

#include <cstdint>
#include <istream>
#include <ostream>

#include <Eigen/Core>

#include "common/nn/thread_pool.h"
#include "common/nn/types.h"

namespace es::nn {

struct AdamConfig {
  float lr = 3e-4f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
};

// PyTorch's torch.optim.Adam (no weight decay, no amsgrad): m and v are the running moments and, at step t,
//   θ ← θ − lr · m̂ / (sqrt(v̂) + eps),   m̂ = m / (1 − β1ᵗ),   v̂ = v / (1 − β2ᵗ).
// The arguments are Refs so that Mlp::params() and Mlp::grads() (Maps) and plain Vectors all bind without a copy.
class Adam {
 public:
  explicit Adam(int n, AdamConfig config = {});

  // One update from the gradients in grads; allocates nothing. Both sizes must be n. On a pool (nullptr: the
  // caller's thread alone) the parts take whole packets of parameters each: the same bits on any number of threads.
  void step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads, ThreadPool* pool = nullptr);

  int size() const { return static_cast<int>(m_.size()); }
  int64_t steps() const { return steps_; }
  const AdamConfig& config() const { return config_; }
  // For learning-rate schedules; the moments are unaffected.
  void set_lr(float lr) { config_.lr = lr; }
  const Vector& first_moment() const { return m_; }
  const Vector& second_moment() const { return v_; }

  // The step count and both moments, checksummed. The config is not stored: it belongs to the run's settings.
  // load throws std::runtime_error (message starting "adam state:") on a size mismatch, corruption or truncation,
  // and leaves this optimizer unchanged then.
  void save(std::ostream& os) const;
  void load(std::istream& is);

 private:
  AdamConfig config_;
  Vector m_;
  Vector v_;
  int64_t steps_ = 0;
};

// target ← (1 − τ)·target + τ·source, element-wise, shared over `pool` as Adam::step is. Sizes must match.
void polyak_update(Eigen::Ref<Vector> target, const Eigen::Ref<const Vector>& source, float tau,
                   ThreadPool* pool = nullptr);

}  // namespace es::nn
