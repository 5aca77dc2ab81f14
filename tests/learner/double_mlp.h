#pragma once
// An MLP's forward pass in double from its float parameters (each layer W, out x in column-major, then b, as
// nn::Mlp lays them out): the loss for finite differences with steps small enough to stay off ReLU kinks.

#include <vector>

#include "common/nn/mlp.h"

namespace es::testing {

inline Eigen::MatrixXd forward_double(const nn::MlpSpec& spec, const Vector& theta, Eigen::MatrixXd x) {
  std::vector<int> widths = {spec.input_dim};
  widths.insert(widths.end(), spec.hidden.begin(), spec.hidden.end());
  widths.push_back(spec.output_dim);
  Eigen::Index at = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    const int in = widths[l], out = widths[l + 1];
    const Eigen::MatrixXd w = Eigen::Map<const Matrix>(theta.data() + at, out, in).cast<double>();
    const Eigen::VectorXd bias = Eigen::Map<const Vector>(theta.data() + at + out * in, out).cast<double>();
    at += out * in + out;
    x = (w * x).colwise() + bias;
    const bool last = l + 2 == widths.size();
    const nn::Activation f = last ? spec.output_activation : spec.hidden_activation;
    if (f == nn::Activation::kRelu) x = x.cwiseMax(0.0);
    if (f == nn::Activation::kTanh) x = x.array().tanh().matrix();
    if (f == nn::Activation::kElu) x = x.unaryExpr([](double v) { return v > 0 ? v : std::expm1(v); });
  }
  return x;
}

}  // namespace es::testing
