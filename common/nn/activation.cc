#include "common/nn/activation.h"

#include <stdexcept>
#include <string>

#include "common/nn/packet_ops.h"

namespace es::nn {
namespace {

void check_same_shape(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, const char* what) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    throw std::invalid_argument(std::string(what) + ": shape mismatch (" + std::to_string(a.rows()) + "x" +
                                std::to_string(a.cols()) + " vs " + std::to_string(b.rows()) + "x" +
                                std::to_string(b.cols()) + ")");
  }
}

void check_activation(Activation activation, const char* what) {
  if (static_cast<unsigned>(activation) > static_cast<unsigned>(Activation::kTanh)) {
    throw std::invalid_argument(std::string(what) + ": invalid activation value");
  }
}

// out = op(a, b) element-wise over same-shaped matrices, in one pass where all three are contiguous.
template <typename Op>
void transform(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> out, Op op) {
  const Eigen::Index rows = out.rows();
  if (a.outerStride() == rows && b.outerStride() == rows && out.outerStride() == rows) {
    detail::transform_packets(a.data(), b.data(), out.data(), out.size(), op);
    return;
  }
  for (Eigen::Index j = 0; j < out.cols(); ++j) {
    detail::transform_packets(a.col(j).data(), b.col(j).data(), out.col(j).data(), rows, op);
  }
}

}  // namespace

void apply_activation(Activation activation, const Eigen::Ref<const Matrix>& pre, Eigen::Ref<Matrix> out) {
  check_same_shape(pre, out, "apply_activation");
  check_activation(activation, "apply_activation");
  transform(pre, pre, out, [activation](const detail::Packet& x, const detail::Packet&) {
    return detail::activate(activation, x);
  });
}

void activation_backward(Activation activation, const Eigen::Ref<const Matrix>& post,
                         const Eigen::Ref<const Matrix>& grad_post, Eigen::Ref<Matrix> grad_pre) {
  check_same_shape(post, grad_post, "activation_backward");
  check_same_shape(post, grad_pre, "activation_backward");
  check_activation(activation, "activation_backward");
  transform(post, grad_post, grad_pre, [activation](const detail::Packet& p, const detail::Packet& g) {
    return detail::activation_grad(activation, p, g);
  });
}

Activation activation_from_string(std::string_view name) {
  for (Activation a : {Activation::kIdentity, Activation::kRelu, Activation::kElu, Activation::kTanh}) {
    if (name == to_string(a)) return a;
  }
  throw std::invalid_argument("unknown activation '" + std::string(name) +
                              "' (expected one of: identity, relu, elu, tanh)");
}

std::string_view to_string(Activation activation) {
  switch (activation) {
    case Activation::kIdentity: return "identity";
    case Activation::kRelu: return "relu";
    case Activation::kElu: return "elu";
    case Activation::kTanh: return "tanh";
  }
  throw std::invalid_argument("to_string: invalid activation value");
}

}  // namespace es::nn
