#include "common/nn/mlp.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>

namespace es::nn {
namespace {

void check_dim(int dim, const char* what) {
  if (dim <= 0) throw std::invalid_argument(std::string("MlpSpec: ") + what + " must be positive, got " +
                                            std::to_string(dim));
}

std::string shape(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

}  // namespace

int parameter_count(const MlpSpec& spec) {
  check_dim(spec.input_dim, "input_dim");
  check_dim(spec.output_dim, "output_dim");
  int64_t total = 0;
  int64_t in = spec.input_dim;
  auto add_layer = [&](int out) {
    total += (in + 1) * static_cast<int64_t>(out);
    if (total > INT_MAX) throw std::invalid_argument("MlpSpec " + to_string(spec) + ": over INT_MAX parameters");
    in = out;
  };
  for (int h : spec.hidden) {
    check_dim(h, "hidden width");
    add_layer(h);
  }
  add_layer(spec.output_dim);
  return static_cast<int>(total);
}

std::string to_string(const MlpSpec& spec) {
  std::string s = std::to_string(spec.input_dim);
  for (int h : spec.hidden) {
    s += '-';
    s += std::to_string(h);
  }
  s += '-';
  s += std::to_string(spec.output_dim);
  return s;
}

Mlp::Mlp(MlpSpec spec) : spec_(std::move(spec)) {
  const int n = parameter_count(spec_);
  const int num_layers = static_cast<int>(spec_.hidden.size()) + 1;
  Eigen::Index offset = 0;
  int in = spec_.input_dim;
  for (int l = 0; l < num_layers; ++l) {
    Layer layer;
    layer.in = in;
    layer.out = l + 1 < num_layers ? spec_.hidden[l] : spec_.output_dim;
    layer.activation = l + 1 < num_layers ? spec_.hidden_activation : spec_.output_activation;
    layer.weight_offset = offset;
    layer.bias_offset = offset + static_cast<Eigen::Index>(layer.out) * layer.in;
    offset = layer.bias_offset + layer.out;
    layers_.push_back(layer);
    in = layer.out;
  }
  params_ = Vector::Zero(n);
  grads_ = Vector::Zero(n);
  pre_.resize(num_layers);
  post_.resize(num_layers);
  grad_pre_.resize(num_layers);
  input_grad_.resize(num_layers);
}

Eigen::Map<Matrix> Mlp::weight(int l) {
  const Layer& layer = layers_.at(l);
  return {params_.data() + layer.weight_offset, layer.out, layer.in};
}
Eigen::Map<const Matrix> Mlp::weight(int l) const {
  const Layer& layer = layers_.at(l);
  return {params_.data() + layer.weight_offset, layer.out, layer.in};
}
Eigen::Map<Vector> Mlp::bias(int l) {
  const Layer& layer = layers_.at(l);
  return {params_.data() + layer.bias_offset, layer.out};
}
Eigen::Map<const Vector> Mlp::bias(int l) const {
  const Layer& layer = layers_.at(l);
  return {params_.data() + layer.bias_offset, layer.out};
}
Eigen::Map<Matrix> Mlp::weight_grad(int l) {
  const Layer& layer = layers_.at(l);
  return {grads_.data() + layer.weight_offset, layer.out, layer.in};
}
Eigen::Map<const Matrix> Mlp::weight_grad(int l) const {
  const Layer& layer = layers_.at(l);
  return {grads_.data() + layer.weight_offset, layer.out, layer.in};
}
Eigen::Map<Vector> Mlp::bias_grad(int l) {
  const Layer& layer = layers_.at(l);
  return {grads_.data() + layer.bias_offset, layer.out};
}
Eigen::Map<const Vector> Mlp::bias_grad(int l) const {
  const Layer& layer = layers_.at(l);
  return {grads_.data() + layer.bias_offset, layer.out};
}

void Mlp::init_default(Rng& rng) {
  for (const Layer& layer : layers_) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(layer.in));
    // W and b are adjacent in params(), so one pass in buffer order covers both.
    const Eigen::Index end = layer.bias_offset + layer.out;
    for (Eigen::Index i = layer.weight_offset; i < end; ++i) {
      params_[i] = static_cast<float>(rng.uniform(-bound, bound));
    }
  }
}

void Mlp::resize_batch(Eigen::Index batch) {
  batch_ = batch;
  Eigen::Index workspace = 0;
  for (size_t l = 0; l < layers_.size(); ++l) {
    Layer& layer = layers_[l];
    const bool identity = layer.activation == Activation::kIdentity;
    pre_[l].resize(layer.out, batch);
    post_[l].resize(identity ? 0 : layer.out, identity ? 0 : batch);
    grad_pre_[l].resize(identity ? 0 : layer.out, identity ? 0 : batch);
    input_grad_[l].resize(layer.in, batch);
    layer.forward_product = Gemm(Gemm::Op::kNN, layer.out, batch, layer.in);
    layer.weight_grad_product = Gemm(Gemm::Op::kNT, layer.out, layer.in, batch);
    layer.input_grad_product = Gemm(Gemm::Op::kTN, layer.in, batch, layer.out);
    for (const Gemm* g : {&layer.forward_product, &layer.weight_grad_product, &layer.input_grad_product}) {
      workspace = std::max(workspace, g->workspace_size());
    }
  }
  gemm_workspace_.resize(workspace);
}

const Matrix& Mlp::layer_output(int l) const {
  return layers_[l].activation == Activation::kIdentity ? pre_[l] : post_[l];
}

const Matrix& Mlp::forward(const Eigen::Ref<const Matrix>& x) {
  if (x.rows() != spec_.input_dim) {
    throw std::invalid_argument("Mlp::forward: expected input with " + std::to_string(spec_.input_dim) +
                                " rows for MLP " + to_string(spec_) + ", got " + shape(x.rows(), x.cols()));
  }
  // Backward needs this batch's input for dW of the first layer, and the caller's x need not outlive the call.
  // Copied before any resize, so x may even be a view of this MLP's previous output.
  input_ = x;
  if (x.cols() != batch_) resize_batch(x.cols());
  for (int l = 0; l < num_layers(); ++l) {
    const Layer& layer = layers_[l];
    Matrix& z = pre_[l];
    // Seeding z with the bias lets the product accumulate onto it, which saves a separate zeroing pass.
    z.colwise() = bias(l);
    layer.forward_product.accumulate(weight(l), layer_input(l), z, gemm_workspace_.data());
    if (layer.activation != Activation::kIdentity) apply_activation(layer.activation, z, post_[l]);
  }
  return layer_output(num_layers() - 1);
}

const Matrix& Mlp::backward(const Eigen::Ref<const Matrix>& grad_output, bool want_param_grads) {
  if (batch_ < 0) throw std::logic_error("Mlp::backward called before any forward");
  if (grad_output.rows() != spec_.output_dim || grad_output.cols() != batch_) {
    throw std::invalid_argument("Mlp::backward: expected grad_output " + shape(spec_.output_dim, batch_) +
                                " (the last forward's output), got " + shape(grad_output.rows(), grad_output.cols()));
  }
  const int last = num_layers() - 1;
  backward_layer(last, grad_output, want_param_grads);
  for (int l = last - 1; l >= 0; --l) backward_layer(l, input_grad_[l + 1], want_param_grads);
  return input_grad_[0];
}

void Mlp::backward_layer(int l, const Eigen::Ref<const Matrix>& grad_post, bool want_param_grads) {
  const Activation activation = layers_[l].activation;
  if (activation == Activation::kIdentity) {
    backward_linear(l, grad_post, want_param_grads);
    return;
  }
  activation_backward(activation, pre_[l], post_[l], grad_post, grad_pre_[l]);
  backward_linear(l, grad_pre_[l], want_param_grads);
}

void Mlp::backward_linear(int l, const Eigen::Ref<const Matrix>& grad_pre, bool want_param_grads) {
  const Layer& layer = layers_[l];
  float* workspace = gemm_workspace_.data();
  if (want_param_grads) {
    Eigen::Map<Matrix> dw = weight_grad(l);
    dw.setZero();
    layer.weight_grad_product.accumulate(grad_pre, layer_input(l), dw, workspace);
    bias_grad(l).noalias() = grad_pre.rowwise().sum();
  }
  Matrix& dx = input_grad_[l];
  dx.setZero();
  layer.input_grad_product.accumulate(weight(l), grad_pre, dx, workspace);
}

}  // namespace es::nn
