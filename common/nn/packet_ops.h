#pragma once
// Element-wise math on Eigen's widest float packet, shared by the activation functions and the GEMM epilogues.
// Every element goes through these packet instructions, never a scalar twin (Eigen's scalar tanh and expm1 round
// differently), and each lane depends only on its own inputs: so a result never depends on how work was split
// into packets or threads.

#include <algorithm>

#include <Eigen/Core>

#include "common/nn/activation.h"

namespace es::nn::detail {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacketSize = Eigen::internal::packet_traits<float>::size;

inline Packet activate(Activation activation, const Packet& x) {
  using namespace Eigen::internal;
  const Packet zero = pzero(x);
  switch (activation) {
    case Activation::kIdentity: return x;
    case Activation::kRelu: return pmax(x, zero);
    // For x > 0 the expm1 term is expm1(0) = 0, and clamping first keeps exp from overflowing.
    case Activation::kElu: return padd(pmax(x, zero), pexpm1(pmin(x, zero)));
    case Activation::kTanh: return ptanh(x);
  }
  return x;
}

// grad ⊙ f'(pre), written in terms of post = f(pre) (post > 0 exactly where pre > 0 for ReLU and ELU).
inline Packet activation_grad(Activation activation, const Packet& post, const Packet& grad) {
  using namespace Eigen::internal;
  const Packet zero = pzero(grad), one = pset1<Packet>(1.0f);
  switch (activation) {
    case Activation::kIdentity: return grad;
    // ReLU's derivative at exactly 0 is taken as 0, as PyTorch does.
    case Activation::kRelu: return pand(grad, pcmp_lt(zero, post));
    // For pre <= 0, d/dx (e^x − 1) = e^x = post + 1.
    case Activation::kElu: return pselect(pcmp_lt(zero, post), grad, pmul(grad, padd(post, one)));
    case Activation::kTanh: return pmul(grad, psub(one, pmul(post, post)));
  }
  return grad;
}

// out[i] = op(a[i], b[i]) for i < n, where op maps packets to a packet; the tail goes through a padded packet.
// out may alias a or b.
template <typename Op>
void transform_packets(const float* a, const float* b, float* out, Eigen::Index n, Op op) {
  using namespace Eigen::internal;
  Eigen::Index i = 0;
  for (; i + kPacketSize <= n; i += kPacketSize) pstoreu(out + i, op(ploadu<Packet>(a + i), ploadu<Packet>(b + i)));
  if (i == n) return;
  alignas(EIGEN_MAX_ALIGN_BYTES) float ta[kPacketSize] = {}, tb[kPacketSize] = {}, to[kPacketSize];
  std::copy(a + i, a + n, ta);
  std::copy(b + i, b + n, tb);
  pstore(to, op(pload<Packet>(ta), pload<Packet>(tb)));
  std::copy(to, to + (n - i), out + i);
}

}  // namespace es::nn::detail
