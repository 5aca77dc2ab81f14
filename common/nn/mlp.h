#pragma once
// A multilayer perceptron over features × batch column-major float matrices, with hand-written backward.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/nn/activation.h"
#include "common/nn/gemm.h"
#include "common/rng.h"

namespace es::nn {

struct MlpSpec {
  int input_dim = 0;
  std::vector<int> hidden;
  int output_dim = 0;
  Activation hidden_activation = Activation::kRelu;
  Activation output_activation = Activation::kIdentity;

  bool operator==(const MlpSpec&) const = default;
};

// Weights plus biases of every layer; throws std::invalid_argument for a non-positive width or a count over INT_MAX.
int parameter_count(const MlpSpec& spec);
// The layer widths joined by '-', e.g. "11-256-256-3".
std::string to_string(const MlpSpec& spec);

// An MLP whose weights and biases all live in ONE contiguous float buffer (params()), with a matching gradient
// buffer (grads()), so that Adam, Polyak averaging, checkpointing and weight publishing each act on one flat array.
// Layer l computes y = W x + b with W (out × in) column-major, stored as W then b, layer after layer.
// Copies are deep and independent: layer views are built from offsets on demand, never stored.
class Mlp {
 public:
  explicit Mlp(MlpSpec spec);

  const MlpSpec& spec() const { return spec_; }
  int num_params() const { return static_cast<int>(params_.size()); }
  int num_layers() const { return static_cast<int>(layers_.size()); }

  Eigen::Map<Vector> params() { return {params_.data(), params_.size()}; }
  Eigen::Map<const Vector> params() const { return {params_.data(), params_.size()}; }
  Eigen::Map<Vector> grads() { return {grads_.data(), grads_.size()}; }
  Eigen::Map<const Vector> grads() const { return {grads_.data(), grads_.size()}; }

  // Views into params() and grads(): weight(l) is out × in, bias(l) has out entries.
  Eigen::Map<Matrix> weight(int l);
  Eigen::Map<const Matrix> weight(int l) const;
  Eigen::Map<Vector> bias(int l);
  Eigen::Map<const Vector> bias(int l) const;
  Eigen::Map<Matrix> weight_grad(int l);
  Eigen::Map<const Matrix> weight_grad(int l) const;
  Eigen::Map<Vector> bias_grad(int l);
  Eigen::Map<const Vector> bias_grad(int l) const;

  // PyTorch nn.Linear default: W and b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)), drawn in params() order.
  void init_default(Rng& rng);

  // Forward pass over a batch (input_dim × B). Keeps pre/post activations for backward. Returns output
  // (output_dim × B), a reference valid until the next forward. Buffers are resized only when B changes, so a
  // constant batch size allocates nothing.
  const Matrix& forward(const Eigen::Ref<const Matrix>& x);

  // Backward from dL/d(output) (output_dim × B) of the LAST forward. If want_param_grads, OVERWRITES grads() with
  // dL/dθ (not accumulate); otherwise grads() is left untouched. Always returns dL/d(input) (input_dim × B), a
  // reference valid until the next backward or a forward at another batch size.
  const Matrix& backward(const Eigen::Ref<const Matrix>& grad_output, bool want_param_grads = true);

 private:
  struct Layer {
    int in = 0;
    int out = 0;
    Eigen::Index weight_offset = 0;
    Eigen::Index bias_offset = 0;
    Activation activation = Activation::kIdentity;
    // Planned for the current batch size: y = W x, dW = dz xᵀ, dx = Wᵀ dz.
    Gemm forward_product, weight_grad_product, input_grad_product;
  };

  void resize_batch(Eigen::Index batch);
  // An identity layer's output is its pre-activation; no separate copy is kept.
  const Matrix& layer_output(int l) const;
  const Matrix& layer_input(int l) const { return l == 0 ? input_ : layer_output(l - 1); }
  // Backpropagates through layer l given dL/d(layer output), leaving dL/d(layer input) in input_grad_[l].
  void backward_layer(int l, const Eigen::Ref<const Matrix>& grad_post, bool want_param_grads);
  void backward_linear(int l, const Eigen::Ref<const Matrix>& grad_pre, bool want_param_grads);

  MlpSpec spec_;
  std::vector<Layer> layers_;
  Vector params_;
  Vector grads_;

  // Per-batch buffers; batch_ < 0 until the first forward.
  Eigen::Index batch_ = -1;
  Matrix input_;
  std::vector<Matrix> pre_;         // W x + b, out × B
  std::vector<Matrix> post_;        // f(pre), left empty for identity layers
  std::vector<Matrix> grad_pre_;    // dL/d(pre), left empty for identity layers (dL/d(post) is used directly)
  std::vector<Matrix> input_grad_;  // dL/d(layer input), in × B
  Vector gemm_workspace_;           // packing buffers shared by every product, sized for the largest
};

}  // namespace es::nn
