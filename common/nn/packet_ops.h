#pragma once
// Element-wise math on Eigen's float packets, shared by the activation functions and the GEMM epilogues. Every
// element goes through these packet instructions, never a scalar twin (Eigen's scalar tanh and expm1 round
// differently), and each lane depends only on its own inputs: so a result never depends on how work was split
// into packets or threads. Nor, except for ELU, on the packet's width: Eigen builds tanh from the same operations
// at every width, but its AVX-512 exp is a polynomial of its own.

#include <algorithm>
#include <type_traits>

#include <Eigen/Core>

#include "common/nn/activation.h"

namespace es::nn::detail {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacketSize = Eigen::internal::packet_traits<float>::size;

// The widest packet of at most 256 bits, which one- and two-column products (acting) run on where the CPU slows
// after wider arithmetic (gemm.h's acting_packets): on Intel's AVX-512 cores any 512-bit arithmetic, down to one
// tanh packet per step, slowed the scalar physics an actor runs next (a Hopper step by 5 %, HalfCheetah 6 %, Ant
// 5 %, on a Xeon), and the narrower FMAs cost a one-column forward pass 0.3–0.8 µs.
using NarrowPacket = std::conditional_t<(kPacketSize > 8), Eigen::internal::packet_traits<float>::half, Packet>;

// Whether f(x) has the same bits on NarrowPacket as on Packet.
constexpr bool same_bits_at_any_width(Activation activation) {
  return activation != Activation::kElu || std::is_same_v<NarrowPacket, Packet>;
}

template <typename P>
P activate(Activation activation, const P& x) {
  using namespace Eigen::internal;
  const P zero = pzero(x);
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
template <typename P>
P activation_grad(Activation activation, const P& post, const P& grad) {
  using namespace Eigen::internal;
  const P zero = pzero(grad), one = pset1<P>(1.0f);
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
