#pragma once
// A multilayer perceptron over features × batch column-major float matrices, with hand-written backward.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/nn/activation.h"
#include "common/nn/gemm.h"
#include "common/nn/thread_pool.h"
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

  // Runs the products of every forward and backward on this pool's threads (nullptr: on the caller's), splitting
  // each layer's rows between them: the results are the same bits for any number of threads. The pool must outlive
  // this MLP's use of it; copies share it.
  void set_thread_pool(ThreadPool* pool);

  // Forward pass over a batch (input_dim × B). Keeps each layer's output for backward. Returns output
  // (output_dim × B), a reference valid until the next forward. Buffers are resized only when B changes, so a
  // constant batch size allocates nothing.
  const Matrix& forward(const Eigen::Ref<const Matrix>& x);
  // As forward, but reads x in place instead of copying it: x must stay alive and unchanged until the last backward
  // from this forward (in this MLP or a copy of it), which reads it for the first layer's weight gradient.
  const Matrix& forward_view(const Matrix& x);
  const Matrix& forward_view(Matrix&&) = delete;  // a temporary would be gone by then
  // The last forward's output.
  const Matrix& output() const { return out_.back(); }

  // Backward from dL/d(output) (output_dim × B) of the LAST forward. If want_param_grads, OVERWRITES grads() with
  // dL/dθ (not accumulate); otherwise grads() is left untouched. Returns dL/d(input) for the input rows
  // [first_input_row, input_dim) ((input_dim − first_input_row) × B: a critic's action rows, say), a view valid
  // until the next backward or a forward at another batch size.
  Eigen::Block<const Matrix> backward(const Eigen::Ref<const Matrix>& grad_output, bool want_param_grads = true,
                                      int first_input_row = 0);
  // dL/dθ into grads() only, skipping the first layer's input product: a training step whose input is data.
  void backward_params(const Eigen::Ref<const Matrix>& grad_output);

 private:
  struct Layer {
    int in = 0;
    int out = 0;
    Eigen::Index weight_offset = 0;
    Eigen::Index bias_offset = 0;
    Activation activation = Activation::kIdentity;
    // Planned for the current batch size: y = f(W x + b), dW = dz xᵀ, dx = Wᵀ dz (the first layer's for the input
    // rows last asked for).
    Gemm forward_product, weight_grad_product, input_grad_product;
  };

  void resize_batch(Eigen::Index batch);
  const Matrix& layer_input(int l) const {
    return l > 0 ? out_[l - 1] : input_view_ != nullptr ? *input_view_ : input_;
  }
  void check_input(const Eigen::Ref<const Matrix>& x) const;
  const Matrix& run_forward();
  // dL/dθ of layer l (if want_param_grads) and dL/d(its input) (if wanted), from g = dL/d(W x + b).
  void backward_layer(int l, const Eigen::Ref<const Matrix>& g, bool want_param_grads, int first_input_row);
  // Calls task(part, parts) on the pool's threads if `split`, else task(0, 1) here.
  template <typename Task>
  void parallel(bool split, Task&& task);
  // Grows every thread's stretch of the workspace to at least `floats`.
  void reserve_workspace(Eigen::Index floats);
  float* workspace(int part) { return workspace_.data() + part * workspace_stride_; }

  MlpSpec spec_;
  std::vector<Layer> layers_;
  Vector params_;
  Vector grads_;
  ThreadPool* pool_ = nullptr;

  // Per-batch buffers; batch_ < 0 until the first forward (and after a new pool).
  Eigen::Index batch_ = -1;
  Matrix input_;                        // forward's copy of its input
  const Matrix* input_view_ = nullptr;  // forward_view's input, read in place
  std::vector<Matrix> out_;   // f(W x + b), out × B (for an identity layer, W x + b itself)
  std::vector<Matrix> grad_;  // dL/d(W x + b), out × B; empty for an identity last layer, whose is grad_output
  Matrix input_grad_;         // dL/d(input), of which the rows from input_grad_from_ on are up to date
  int input_grad_from_ = 0;   // the first input row input_grad_product is planned for
  Vector workspace_;          // packing buffers, one stretch per thread, each sized for the largest product
  Eigen::Index workspace_stride_ = 0;
};

}  // namespace es::nn
