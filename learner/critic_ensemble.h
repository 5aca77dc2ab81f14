#pragma once
// K critics Q_k(s, a) with their target copies and optimizers — the part TD3, SAC and REDQ share. It computes
// the ES-penalized bootstrap value from the target critics, regresses every critic to one target, and gives the
// actor the gradient of the critics' mean with respect to the action. Allocates nothing at a fixed batch size.
//
// On a pool of T threads, T critics at a time run whole, one per thread (no thread waits on another inside a
// critic), and the K mod T left over share each of their layers between the threads. Either way every critic
// computes the same bits, and their results are combined in critic order: the number of threads changes nothing.

#include <span>
#include <vector>

#include "common/binary_io.h"
#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/rng.h"
#include "learner/es_target.h"

namespace es {

// What a critic regularizer (CQL's penalty, MCQ's pseudo-targets) adds to every critic's regression: N more
// (state, action) columns, and a loss on the critics' values there.
class CriticRegularizer {
 public:
  virtual ~CriticRegularizer() = default;
  virtual const Matrix& obs() const = 0;     // obs x N
  virtual const Matrix& action() const = 0;  // act x N
  // The weight of the data's MSE term (MCQ's λ; 1 otherwise).
  virtual float data_weight() const { return 1.0f; }
  // q is 1 x (B + N): the batch's values, then the columns'. Adds dLoss/dq into *grad (same shape) and returns
  // the loss. Allocates nothing.
  virtual float add_loss(const Eigen::Ref<const Matrix>& q, Eigen::Index batch, Matrix* grad) const = 0;
};

class CriticEnsemble {
 public:
  // The critics run on `pool` (nullptr: the caller's thread), which must outlive the ensemble.
  CriticEnsemble(int obs_dim, int act_dim, int critics, const std::vector<int>& hidden, float lr, Rng& init_rng,
                 nn::ThreadPool* pool = nullptr);

  int size() const { return static_cast<int>(critics_.size()); }
  const nn::Mlp& critic(int k) const { return critics_[k]; }
  const nn::Mlp& target(int k) const { return targets_[k]; }

  // next_value (1 x B) = min − α·std over the target critics at (s', a') — over all K, or over `subset` (REDQ's
  // random M) when it is not empty. Returns the batch's ensemble disagreement (mean std over all K). With a subset
  // and measure_disagreement false, only the subset's critics run (REDQ's 2 of 10) and it returns NaN.
  float next_value(const Eigen::Ref<const Matrix>& next_obs, const Eigen::Ref<const Matrix>& next_action,
                   const EsConfig& es, std::span<const int> subset, bool measure_disagreement, Matrix* next_value);
  // One Adam step of every critic on MSE(Q_k(s, a), target), weighted and joined by the regularizer's loss on
  // its columns when one is given. Returns the loss summed over critics; *q_mean = mean Q(s, a) over the data.
  float regress(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                const Eigen::Ref<const Matrix>& target, float* q_mean, const CriticRegularizer* reg = nullptr);
  // Q_k(s, a) of every critic (K x N) for N columns in whole batches of B, the batch size the critics train at
  // (so no buffer changes size): MCQ's pseudo-targets. Touches no parameter gradient.
  void values(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action, Eigen::Index batch,
              Matrix* q);
  // d mean_k Q_k(s, a) / da (act x B) into *grad_action, over the first `critics` critics (0: all K), without
  // touching the critics' parameter gradients. Returns the mean over those k and the batch of Q_k(s, a), and
  // into *mean_abs_q (when given) the batch mean of |mean_k Q_k(s, a)|, TD3+BC's normalizer.
  float mean_q_action_gradient(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                               Matrix* grad_action, int critics = 0, float* mean_abs_q = nullptr);
  // d min_k Q_k(s, a) / da (act x B) into *grad_action, each column through its lowest critic (SAC's and MCQ's
  // reference actors), without touching the critics' parameter gradients. Returns the batch mean of min_k Q_k(s, a).
  float min_q_action_gradient(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                              Matrix* grad_action);
  void update_targets(float tau);

  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  void stage(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action);
  // wide_input_ = [s; a] for the data, then the regularizer's columns.
  void stage_wide(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                  const CriticRegularizer& reg);
  // Calls task(k) for every critic k of ks (default: all), spread over the pool as the class comment says.
  template <typename Task>
  void for_each_critic(Task&& task);
  template <typename Task>
  void for_each_critic(std::span<const int> ks, Task&& task);

  int obs_dim_;
  nn::ThreadPool* pool_;
  int whole_;  // critics 0 .. whole_ − 1 run whole on one thread each, T at a time
  std::vector<nn::Mlp> critics_, targets_;
  // Copies of the critics that run a regularizer's B + N-column batch, so that no network's buffers change size
  // between the regression and the actor's B columns (a fixed batch size allocates nothing). Made on the first
  // regularized step; their parameters are the critics', copied in before each use.
  std::vector<nn::Mlp> wide_;
  std::vector<nn::Adam> optimizers_;
  std::vector<int> all_;  // 0 … K − 1
  Matrix state_action_;  // (obs + act) x B
  Matrix wide_input_;    // (obs + act) x (B + N), a regularizer's batch
  Matrix q_next_;        // K x B; with a subset and no disagreement, only the subset's rows are fresh
  Matrix q_subset_;
  Matrix q_actor_;       // critics x B: Q_k(s, π(s)) of the actor's critics
  Matrix grad_mean_;     // 1 x B, d mean_k Q_k / d Q_k
  // Per critic, so that critics on different threads never share a buffer.
  std::vector<Matrix> grad_q_;       // 1 x B
  std::vector<Matrix> grad_action_;  // act x B
  std::vector<Matrix> lowest_;       // 1 x B: 1 where critic k is the lowest of the column, else 0
  std::vector<double> q_sum_;
  std::vector<float> loss_;
};

// Writes a network's parameter count and values; load_params refuses another count, naming `what`.
void save_params(BinaryWriter& w, const nn::Mlp& net);
void load_params(BinaryReader& r, nn::Mlp& net, const char* what);

}  // namespace es
