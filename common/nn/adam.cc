#include "common/nn/adam.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "common/nn/binary_io.h"
#include "common/nn/flush_denormals.h"

namespace es::nn {
namespace {

constexpr uint32_t kAdamMagic = 0x44415345;  // "ESAD" in file byte order
constexpr uint32_t kAdamVersion = 1;

struct Coefficients {
  float b1, one_minus_b1, b2, one_minus_b2, step_size, sqrt_correction2, eps;
};

// One element, or one packet of elements, of the update, in PyTorch's order of operations:
//   m ← β1·m + (1 − β1)·g,  v ← β2·v + (1 − β2)·g²,  θ ← θ − step_size · m / (sqrt(v) / sqrt(1 − β2ᵗ) + eps).
// T is float or a packet: Eigen's p* functions cover both, so the tail gets the same operations as the body.
template <typename T>
EIGEN_ALWAYS_INLINE void update(const Coefficients& c, const T& g, T& m, T& v, T& theta) {
  using namespace Eigen::internal;
  m = padd(pmul(pset1<T>(c.b1), m), pmul(pset1<T>(c.one_minus_b1), g));
  v = padd(pmul(pset1<T>(c.b2), v), pmul(pset1<T>(c.one_minus_b2), pmul(g, g)));
  theta = psub(theta, pmul(pset1<T>(c.step_size),
                           pdiv(m, padd(pdiv(psqrt(v), pset1<T>(c.sqrt_correction2)), pset1<T>(c.eps)))));
}

// The update of elements [begin, end), in packets from begin and then one by one.
void update_range(const Coefficients& c, float* theta, const float* g, float* m, float* v, Eigen::Index begin,
                  Eigen::Index end) {
  using Packet = Eigen::internal::packet_traits<float>::type;
  constexpr Eigen::Index kSize = Eigen::internal::packet_traits<float>::size;
  Eigen::Index i = begin;
  for (; i + kSize <= end; i += kSize) {
    using Eigen::internal::ploadu;
    using Eigen::internal::pstoreu;
    Packet pm = ploadu<Packet>(m + i), pv = ploadu<Packet>(v + i), pt = ploadu<Packet>(theta + i);
    update(c, ploadu<Packet>(g + i), pm, pv, pt);
    pstoreu(m + i, pm);
    pstoreu(v + i, pv);
    pstoreu(theta + i, pt);
  }
  for (; i < end; ++i) update(c, g[i], m[i], v[i], theta[i]);
}

// Calls body(range) for each part's share of [0, n) on pool, or for all of it without one.
template <typename Body>
void for_each_share(Eigen::Index n, ThreadPool* pool, Body&& body) {
  if (pool == nullptr) {
    body(Range{0, n});
    return;
  }
  constexpr Eigen::Index kSize = Eigen::internal::packet_traits<float>::size;
  pool->run([&](int part, int parts) { body(split(n, kSize, part, parts)); });
}

}  // namespace

Adam::Adam(int n, AdamConfig config) : config_(config) {
  if (n < 0) throw std::invalid_argument("Adam: negative parameter count");
  m_ = Vector::Zero(n);
  v_ = Vector::Zero(n);
}

void Adam::step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads, ThreadPool* pool) {
  if (params.size() != m_.size() || grads.size() != m_.size()) {
    throw std::invalid_argument("Adam::step: expected " + std::to_string(m_.size()) +
                                " parameters and gradients, got " + std::to_string(params.size()) + " and " +
                                std::to_string(grads.size()));
  }
  ++steps_;
  // Bias corrections in double: β2ᵗ stays near 1 for thousands of steps, where float would lose most digits.
  const double t = static_cast<double>(steps_);
  const double correction1 = 1.0 - std::pow(static_cast<double>(config_.beta1), t);
  const double correction2 = 1.0 - std::pow(static_cast<double>(config_.beta2), t);
  const auto step_size = static_cast<float>(config_.lr / correction1);
  const auto sqrt_correction2 = static_cast<float>(std::sqrt(correction2));
  const Coefficients c{.b1 = config_.beta1,
                       .one_minus_b1 = 1.0f - config_.beta1,
                       .b2 = config_.beta2,
                       .one_minus_b2 = 1.0f - config_.beta2,
                       .step_size = step_size,
                       .sqrt_correction2 = sqrt_correction2,
                       .eps = config_.eps};
  // One pass over the four arrays: the update is bound by their memory traffic.
  for_each_share(m_.size(), pool, [&](Range r) {
    // A parameter whose gradient stays zero (a dead ReLU's weights) has m decay by β1 a step into subnormals,
    // where each operation on it costs an assist on Intel cores (18 % of es-train's time there). Flushed, m is 0
    // below FLT_MIN, and θ moves the same: step_size · m / (sqrt(v) + eps) would be far below θ's last bit.
    const ScopedFlushDenormals flush;  // on each thread: the mode is per thread
    update_range(c, params.data(), grads.data(), m_.data(), v_.data(), r.begin, r.end);
  });
}

void Adam::save(std::ostream& os) const {
  detail::ChecksummedWriter w(os, "adam state");
  w.field(kAdamMagic);
  w.field(kAdamVersion);
  w.field(static_cast<int64_t>(m_.size()));
  w.field(steps_);
  w.bytes(m_.data(), sizeof(float) * static_cast<size_t>(m_.size()));
  w.bytes(v_.data(), sizeof(float) * static_cast<size_t>(v_.size()));
  w.finish();
}

void Adam::load(std::istream& is) {
  detail::ChecksummedReader r(is, "adam state");
  if (r.field<uint32_t>("magic") != kAdamMagic) r.fail("bad magic (not an Adam state)");
  const auto version = r.field<uint32_t>("version");
  if (version != kAdamVersion) {
    r.fail("unsupported format version " + std::to_string(version) + " (expected " + std::to_string(kAdamVersion) +
           ")");
  }
  const auto n = r.field<int64_t>("parameter count");
  if (n != m_.size()) {
    r.fail("expected " + std::to_string(m_.size()) + " parameters, found " + std::to_string(n));
  }
  const auto steps = r.field<int64_t>("step count");
  if (steps < 0) r.fail("negative step count " + std::to_string(steps));
  // Read into temporaries so that a failed load leaves the optimizer as it was.
  Vector m(n), v(n);
  r.bytes(m.data(), sizeof(float) * static_cast<size_t>(n), "first moment");
  r.bytes(v.data(), sizeof(float) * static_cast<size_t>(n), "second moment");
  r.verify_checksum();
  m_ = std::move(m);
  v_ = std::move(v);
  steps_ = steps;
}

void polyak_update(Eigen::Ref<Vector> target, const Eigen::Ref<const Vector>& source, float tau, ThreadPool* pool) {
  if (target.size() != source.size()) {
    throw std::invalid_argument("polyak_update: target has " + std::to_string(target.size()) +
                                " entries, source has " + std::to_string(source.size()));
  }
  for_each_share(target.size(), pool, [&](Range r) {
    target.segment(r.begin, r.size()).array() =
        (1.0f - tau) * target.segment(r.begin, r.size()).array() + tau * source.segment(r.begin, r.size()).array();
  });
}

}  // namespace es::nn
