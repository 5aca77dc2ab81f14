#include "common/nn/mlp.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>

#include "common/nn/packet_ops.h"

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
  out_.resize(num_layers);
  grad_.resize(num_layers);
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

void Mlp::set_thread_pool(ThreadPool* pool) {
  pool_ = pool;
  batch_ = -1;  // the workspace is per thread: re-planned at the next forward
}

void Mlp::resize_batch(Eigen::Index batch) {
  batch_ = batch;
  Eigen::Index workspace = 0;
  const int last = num_layers() - 1;
  for (int l = 0; l <= last; ++l) {
    Layer& layer = layers_[l];
    out_[l].resize(layer.out, batch);
    const bool grad_is_callers = l == last && layer.activation == Activation::kIdentity;
    grad_[l].resize(grad_is_callers ? 0 : layer.out, grad_is_callers ? 0 : batch);
    layer.forward_product = Gemm(Gemm::Op::kNN, layer.out, batch, layer.in);
    layer.weight_grad_product = Gemm(Gemm::Op::kNT, layer.out, layer.in, batch);
    // Planned for every input row, which needs the most workspace; backward re-plans the first layer's.
    layer.input_grad_product = Gemm(Gemm::Op::kTN, layer.in, batch, layer.out);
    for (const Gemm* g : {&layer.forward_product, &layer.weight_grad_product, &layer.input_grad_product}) {
      workspace = std::max(workspace, g->workspace_size());
    }
  }
  input_grad_.resize(spec_.input_dim, batch);
  input_grad_from_ = 0;
  workspace_stride_ = 0;
  reserve_workspace(workspace);
}

void Mlp::reserve_workspace(Eigen::Index floats) {
  // Whole cache lines per thread keep every stretch aligned and the threads off each other's lines.
  const Eigen::Index stride = (floats + 15) / 16 * 16;
  if (stride <= workspace_stride_) return;
  workspace_stride_ = stride;
  workspace_.resize(workspace_stride_ * (pool_ != nullptr ? pool_->size() : 1));
}

template <typename Task>
void Mlp::parallel(bool split, Task&& task) {
  if (split && pool_ != nullptr) {
    pool_->run(task);
  } else {
    task(0, 1);
  }
}

void Mlp::check_input(const Eigen::Ref<const Matrix>& x) const {
  if (x.rows() != spec_.input_dim) {
    throw std::invalid_argument("Mlp::forward: expected input with " + std::to_string(spec_.input_dim) +
                                " rows for MLP " + to_string(spec_) + ", got " + shape(x.rows(), x.cols()));
  }
}

const Matrix& Mlp::forward(const Eigen::Ref<const Matrix>& x) {
  check_input(x);
  // Backward needs this batch's input for dW of the first layer, and the caller's x need not outlive the call.
  // Copied before any resize, so x may even be a view of this MLP's previous output.
  input_ = x;
  input_view_ = nullptr;
  if (x.cols() != batch_) resize_batch(x.cols());
  return run_forward();
}

const Matrix& Mlp::forward_view(const Matrix& x) {
  check_input(x);
  input_view_ = &x;
  if (x.cols() != batch_) resize_batch(x.cols());
  return run_forward();
}

const Matrix& Mlp::run_forward() {
  for (int l = 0; l < num_layers(); ++l) {
    const Layer& layer = layers_[l];
    const Epilogue ep = Epilogue::bias_activation(layer.activation, bias(l).data());
    const auto w = weight(l);
    const Matrix& in = layer_input(l);
    Matrix& out = out_[l];
    parallel(layer.forward_product.splits(), [&](int part, int parts) {
      layer.forward_product.run(w, in, out, ep, workspace(part), part, parts);
    });
  }
  return out_.back();
}

Eigen::Block<const Matrix> Mlp::backward(const Eigen::Ref<const Matrix>& grad_output, bool want_param_grads,
                                        int first_input_row) {
  if (batch_ < 0) throw std::logic_error("Mlp::backward called before any forward");
  if (grad_output.rows() != spec_.output_dim || grad_output.cols() != batch_) {
    throw std::invalid_argument("Mlp::backward: expected grad_output " + shape(spec_.output_dim, batch_) +
                                " (the last forward's output), got " + shape(grad_output.rows(), grad_output.cols()));
  }
  if (first_input_row < 0 || first_input_row > spec_.input_dim) {
    throw std::invalid_argument("Mlp::backward: first input row " + std::to_string(first_input_row) +
                                " outside [0, " + std::to_string(spec_.input_dim) + "]");
  }
  if (first_input_row < spec_.input_dim && first_input_row != input_grad_from_) {
    Layer& first = layers_[0];
    first.input_grad_product = Gemm(Gemm::Op::kTN, first.in - first_input_row, batch_, first.out);
    input_grad_from_ = first_input_row;
    // Fewer rows can take a kernel that packs more; this allocates only the first time they do.
    reserve_workspace(first.input_grad_product.workspace_size());
  }
  const int last = num_layers() - 1;
  if (layers_[last].activation == Activation::kIdentity) {
    backward_layer(last, grad_output, want_param_grads, first_input_row);
  } else {
    activation_backward(layers_[last].activation, out_[last], grad_output, grad_[last]);
    backward_layer(last, grad_[last], want_param_grads, first_input_row);
  }
  for (int l = last - 1; l >= 0; --l) backward_layer(l, grad_[l], want_param_grads, first_input_row);
  return std::as_const(input_grad_).bottomRows(spec_.input_dim - first_input_row);
}

void Mlp::backward_params(const Eigen::Ref<const Matrix>& grad_output) {
  backward(grad_output, /*want_param_grads=*/true, spec_.input_dim);
}

void Mlp::backward_layer(int l, const Eigen::Ref<const Matrix>& g, bool want_param_grads, int first_input_row) {
  const Layer& layer = layers_[l];
  const bool input_grad = l > 0 || first_input_row < layer.in;
  // Into the layer below, dL/d(its W x + b) straight away; below the first layer, dL/d(input).
  const Activation below = l > 0 ? layers_[l - 1].activation : Activation::kIdentity;
  const Epilogue ep =
      below == Activation::kIdentity ? Epilogue::assign() : Epilogue::activation_grad(below, out_[l - 1]);
  const auto w = weight(l);
  const auto w_in = w.rightCols(layer.in - (l > 0 ? 0 : first_input_row));
  const Eigen::Ref<Matrix> dx =
      l > 0 ? Eigen::Ref<Matrix>(grad_[l - 1]) : Eigen::Ref<Matrix>(input_grad_.bottomRows(layer.in - first_input_row));
  auto dw = weight_grad(l);
  auto db = bias_grad(l);
  const Matrix& x = layer_input(l);
  const bool shared = (want_param_grads && layer.weight_grad_product.splits()) ||
                      (input_grad && layer.input_grad_product.splits());
  parallel(shared, [&](int part, int parts) {
    if (want_param_grads) {
      layer.weight_grad_product.run(g, x, dw, Epilogue::assign(), workspace(part), part, parts);
      // Row sums in column order, the same for every row however the rows are shared.
      const Range rows = split(layer.out, detail::kPacketSize, part, parts);
      if (rows.size() > 0 && g.cols() > 0) {
        auto sum = db.segment(rows.begin, rows.size());
        sum = g.col(0).segment(rows.begin, rows.size());
        for (Eigen::Index j = 1; j < g.cols(); ++j) sum += g.col(j).segment(rows.begin, rows.size());
      }
    }
    if (input_grad) layer.input_grad_product.run(w_in, g, dx, ep, workspace(part), part, parts);
  });
}

}  // namespace es::nn
