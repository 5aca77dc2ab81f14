#include "learner/critic_ensemble.h"

#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "common/nn/loss.h"

namespace es {

void save_params(BinaryWriter& w, const nn::Mlp& net) {
  w.pod<int64_t>(net.num_params());
  w.bytes(net.params().data(), sizeof(float) * static_cast<size_t>(net.num_params()));
}

void load_params(BinaryReader& r, nn::Mlp& net, const char* what) {
  const auto n = r.pod<int64_t>(what);
  if (n != net.num_params())
    r.fail(std::string(what) + " has " + std::to_string(n) + " parameters, this agent's has " +
           std::to_string(net.num_params()) + " (different env or --hidden?)");
  r.bytes(net.params().data(), sizeof(float) * static_cast<size_t>(n), what);
}

CriticEnsemble::CriticEnsemble(int obs_dim, int act_dim, int critics, const std::vector<int>& hidden, float lr,
                               Rng& init_rng, nn::ThreadPool* pool)
    : obs_dim_(obs_dim),
      pool_(pool),
      whole_(pool != nullptr && pool->size() > 1 ? critics / pool->size() * pool->size() : 0),
      all_(static_cast<size_t>(critics)),
      grad_q_(static_cast<size_t>(critics)),
      grad_action_(static_cast<size_t>(critics)),
      lowest_(static_cast<size_t>(critics)),
      q_sum_(static_cast<size_t>(critics)),
      loss_(static_cast<size_t>(critics)) {
  std::iota(all_.begin(), all_.end(), 0);
  if (critics < 2) throw std::invalid_argument("critic ensemble: --critics must be at least 2");
  const nn::MlpSpec spec{.input_dim = obs_dim + act_dim, .hidden = hidden, .output_dim = 1};
  for (int k = 0; k < critics; ++k) {
    critics_.emplace_back(spec);
    // A critic that runs whole on one thread must not use the pool from inside it.
    critics_.back().set_thread_pool(k < whole_ ? nullptr : pool);
    critics_.back().init_default(init_rng);
    targets_.push_back(critics_.back());
    optimizers_.emplace_back(critics_.back().num_params(), nn::AdamConfig{.lr = lr});
  }
}

template <typename Task>
void CriticEnsemble::for_each_critic(Task&& task) {
  for_each_critic(all_, std::forward<Task>(task));
}

template <typename Task>
void CriticEnsemble::for_each_critic(std::span<const int> ks, Task&& task) {
  if (whole_ > 0) {
    pool_->run([&](int part, int parts) {
      int i = 0;  // the i-th whole critic of ks goes to thread i mod T
      for (const int k : ks)
        if (k < whole_ && i++ % parts == part) task(k);
    });
  }
  for (const int k : ks)
    if (k >= whole_) task(k);
}

void CriticEnsemble::stage(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action) {
  state_action_.resize(obs_dim_ + action.rows(), obs.cols());  // no-op at a fixed batch size
  state_action_.topRows(obs_dim_) = obs;
  state_action_.bottomRows(action.rows()) = action;
}

float CriticEnsemble::next_value(const Eigen::Ref<const Matrix>& next_obs, const Eigen::Ref<const Matrix>& next_action,
                                 const EsConfig& es, std::span<const int> subset, bool measure_disagreement,
                                 Matrix* next_value) {
  stage(next_obs, next_action);
  q_next_.resize(size(), next_obs.cols());
  next_value->resize(1, next_obs.cols());
  const std::span<const int> ks = subset.empty() || measure_disagreement ? std::span<const int>(all_) : subset;
  for_each_critic(ks, [&](int k) { targets_[k].forward_view(state_action_); });
  for (const int k : ks) q_next_.row(k) = targets_[k].output();
  float disagreement = std::numeric_limits<float>::quiet_NaN();
  if (subset.empty()) return penalized_next_value(q_next_, es, *next_value);
  if (measure_disagreement) disagreement = penalized_next_value(q_next_, es, *next_value);
  q_subset_.resize(static_cast<Eigen::Index>(subset.size()), next_obs.cols());
  for (size_t i = 0; i < subset.size(); ++i) q_subset_.row(static_cast<Eigen::Index>(i)) = q_next_.row(subset[i]);
  penalized_next_value(q_subset_, es, *next_value);
  return disagreement;
}

void CriticEnsemble::stage_wide(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                                const CriticRegularizer& reg) {
  const Eigen::Index b = obs.cols(), n = reg.action().cols();
  if (reg.obs().cols() != n || reg.obs().rows() != obs_dim_ || reg.action().rows() != action.rows())
    throw std::invalid_argument("critic ensemble: the regularizer's columns do not fit the batch's shapes");
  wide_input_.resize(obs_dim_ + action.rows(), b + n);  // no-op at a fixed batch size
  wide_input_.topLeftCorner(obs_dim_, b) = obs;
  wide_input_.bottomLeftCorner(action.rows(), b) = action;
  wide_input_.topRightCorner(obs_dim_, n) = reg.obs();
  wide_input_.bottomRightCorner(action.rows(), n) = reg.action();
}

float CriticEnsemble::regress(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                              const Eigen::Ref<const Matrix>& target, float* q_mean, const CriticRegularizer* reg) {
  const Eigen::Index b = obs.cols();
  if (reg != nullptr) {
    if (wide_.empty()) wide_ = critics_;
    stage_wide(obs, action, *reg);
  } else {
    stage(obs, action);
  }
  const float data_weight = reg != nullptr ? reg->data_weight() : 1.0f;
  for_each_critic([&](int k) {
    nn::Mlp& net = reg != nullptr ? wide_[k] : critics_[k];
    if (reg != nullptr) net.params() = critics_[k].params();
    const Matrix& q = net.forward_view(reg != nullptr ? wide_input_ : state_action_);
    q_sum_[k] = q.leftCols(b).sum();
    grad_q_[k].resize(1, q.cols());
    loss_[k] = nn::mse_loss(q.leftCols(b), target, grad_q_[k].leftCols(b));
    if (reg != nullptr) {
      loss_[k] *= data_weight;
      grad_q_[k].leftCols(b) *= data_weight;
      grad_q_[k].rightCols(q.cols() - b).setZero();
      loss_[k] += reg->add_loss(q, b, &grad_q_[k]);
    }
    net.backward_params(grad_q_[k]);
    // critic(k).grads() holds the step's dL/dθ either way.
    if (reg != nullptr) critics_[k].grads() = net.grads();
    optimizers_[k].step(critics_[k].params(), critics_[k].grads());
  });
  float loss = 0.0f;
  double q_sum = 0.0;
  for (int k = 0; k < size(); ++k) {
    q_sum += q_sum_[k];
    loss += loss_[k];
  }
  *q_mean = static_cast<float>(q_sum / static_cast<double>(size() * b));
  return loss;
}

void CriticEnsemble::values(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                            Eigen::Index batch, Matrix* q) {
  if (obs.cols() % batch != 0 || action.cols() != obs.cols())
    throw std::invalid_argument("critic ensemble: values wants whole batches of columns");
  q->resize(size(), obs.cols());
  for (Eigen::Index first = 0; first < obs.cols(); first += batch) {
    stage(obs.middleCols(first, batch), action.middleCols(first, batch));
    for_each_critic([&](int k) { critics_[k].forward_view(state_action_); });
    for (int k = 0; k < size(); ++k) q->block(k, first, 1, batch) = critics_[k].output();
  }
}

float CriticEnsemble::mean_q_action_gradient(const Eigen::Ref<const Matrix>& obs,
                                             const Eigen::Ref<const Matrix>& action, Matrix* grad_action,
                                             int critics, float* mean_abs_q) {
  const int n = critics == 0 ? size() : critics;
  if (n < 1 || n > size())
    throw std::invalid_argument("critic ensemble: the actor cannot follow " + std::to_string(n) + " of " +
                                std::to_string(size()) + " critics");
  stage(obs, action);
  grad_mean_.setConstant(1, obs.cols(), 1.0f / static_cast<float>(n));
  if (mean_abs_q != nullptr) q_actor_.resize(n, obs.cols());
  for_each_critic([&](int k) {
    if (k >= n) return;
    const Matrix& q = critics_[k].forward_view(state_action_);
    q_sum_[k] = q.sum();
    if (mean_abs_q != nullptr) q_actor_.row(k) = q;
    grad_action_[k] = critics_[k].backward(grad_mean_, /*want_param_grads=*/false, /*first_input_row=*/obs_dim_);
  });
  grad_action->setZero(action.rows(), action.cols());
  double q_sum = 0.0;
  for (int k = 0; k < n; ++k) {
    q_sum += q_sum_[k];
    *grad_action += grad_action_[k];
  }
  if (mean_abs_q != nullptr) {
    double abs_sum = 0.0;
    for (Eigen::Index j = 0; j < obs.cols(); ++j) abs_sum += std::abs(q_actor_.col(j).sum() / static_cast<float>(n));
    *mean_abs_q = static_cast<float>(abs_sum / static_cast<double>(obs.cols()));
  }
  return static_cast<float>(q_sum / static_cast<double>(n * obs.cols()));
}

float CriticEnsemble::min_q_action_gradient(const Eigen::Ref<const Matrix>& obs,
                                            const Eigen::Ref<const Matrix>& action, Matrix* grad_action) {
  stage(obs, action);
  const Eigen::Index b = obs.cols();
  q_actor_.resize(size(), b);
  for_each_critic([&](int k) { critics_[k].forward_view(state_action_); });
  for (int k = 0; k < size(); ++k) {
    q_actor_.row(k) = critics_[k].output();
    lowest_[k].setZero(1, b);
  }
  double q_sum = 0.0;
  for (Eigen::Index j = 0; j < b; ++j) {
    Eigen::Index k = 0;  // the first of equal minima, as torch.min's gradient takes
    q_sum += q_actor_.col(j).minCoeff(&k);
    lowest_[k](0, j) = 1.0f;
  }
  for_each_critic([&](int k) {
    grad_action_[k] = critics_[k].backward(lowest_[k], /*want_param_grads=*/false, /*first_input_row=*/obs_dim_);
  });
  grad_action->setZero(action.rows(), b);
  for (int k = 0; k < size(); ++k) *grad_action += grad_action_[k];
  return static_cast<float>(q_sum / static_cast<double>(b));
}

void CriticEnsemble::update_targets(float tau) {
  for_each_critic([&](int k) { nn::polyak_update(targets_[k].params(), critics_[k].params(), tau); });
}

void CriticEnsemble::save(BinaryWriter& w) const {
  w.pod<int32_t>(size());
  for (int k = 0; k < size(); ++k) {
    save_params(w, critics_[k]);
    save_params(w, targets_[k]);
    optimizers_[k].save(w.stream());
  }
}

void CriticEnsemble::load(BinaryReader& r) {
  const auto k = r.pod<int32_t>("critic count");
  if (k != size())
    r.fail("checkpoint has " + std::to_string(k) + " critics, --critics is " + std::to_string(size()));
  for (int i = 0; i < k; ++i) {
    load_params(r, critics_[i], "critic");
    load_params(r, targets_[i], "critic target");
    optimizers_[i].load(r.stream());
  }
}

}  // namespace es
