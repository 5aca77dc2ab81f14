#include "common/nn/activation.h"

#include <stdexcept>
#include <string>

namespace es::nn {
namespace {

void check_same_shape(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, const char* what) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    throw std::invalid_argument(std::string(what) + ": shape mismatch (" + std::to_string(a.rows()) + "x" +
                                std::to_string(a.cols()) + " vs " + std::to_string(b.rows()) + "x" +
                                std::to_string(b.cols()) + ")");
  }
}

}  // namespace

void apply_activation(Activation activation, const Eigen::Ref<const Matrix>& pre, Eigen::Ref<Matrix> out) {
  check_same_shape(pre, out, "apply_activation");
  const auto x = pre.array();
  switch (activation) {
    case Activation::kIdentity:
      if (out.data() != pre.data()) out = pre;
      return;
    case Activation::kRelu:
      out.array() = x.max(0.0f);
      return;
    case Activation::kElu:
      // Branch-free form: for x > 0 the expm1 term is expm1(0) = 0, and clamping first keeps exp from overflowing.
      out.array() = x.max(0.0f) + x.min(0.0f).expm1();
      return;
    case Activation::kTanh:
      out.array() = x.tanh();
      return;
  }
  throw std::invalid_argument("apply_activation: invalid activation value");
}

void activation_backward(Activation activation, const Eigen::Ref<const Matrix>& pre,
                         const Eigen::Ref<const Matrix>& post, const Eigen::Ref<const Matrix>& grad_post,
                         Eigen::Ref<Matrix> grad_pre) {
  check_same_shape(pre, post, "activation_backward");
  check_same_shape(pre, grad_post, "activation_backward");
  check_same_shape(pre, grad_pre, "activation_backward");
  const auto g = grad_post.array();
  switch (activation) {
    case Activation::kIdentity:
      if (grad_pre.data() != grad_post.data()) grad_pre = grad_post;
      return;
    case Activation::kRelu:
      grad_pre.array() = (pre.array() > 0.0f).select(g, 0.0f);
      return;
    case Activation::kElu:
      // For x <= 0, d/dx (e^x - 1) = e^x = post + 1, which saves recomputing the exponential.
      grad_pre.array() = (pre.array() > 0.0f).select(g, g * (post.array() + 1.0f));
      return;
    case Activation::kTanh:
      grad_pre.array() = g * (1.0f - post.array().square());
      return;
  }
  throw std::invalid_argument("activation_backward: invalid activation value");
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
