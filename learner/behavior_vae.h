#pragma once
// MCQ's model of the dataset's behaviour (Lyu et al., 2022; BCQ's conditional VAE): an encoder (s, a) → (μ, log σ)
// of a latent z (2·|A| wide, log σ clamped to [−4, 15]) and a decoder (s, z) → â = mid + half_range ⊙ tanh(·),
// trained jointly with the agent on
//   L = mean_j [ Σ_i (â_ij − a_ij)² + KL(N(μ_j, σ_j²) ‖ N(0, I)) ],  z = μ + σ ⊙ ε (reparameterized),
// and sampled with z ~ N(0, I) clipped to ±0.5. Allocates nothing at a fixed batch size; sampling runs the decoder
// in batches of the training size, so its buffers never change size.

#include <vector>

#include "common/action_box.h"
#include "common/binary_io.h"
#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/rng.h"

namespace es {

struct BehaviorVaeConfig {
  std::vector<int> hidden = {750, 750};  // encoder and decoder alike (MCQ's)
  float lr = 1e-3f;
};

class BehaviorVae {
 public:
  BehaviorVae(int obs_dim, ActionBox box, BehaviorVaeConfig config, Rng& init_rng, nn::ThreadPool* pool = nullptr);

  int latent_dim() const { return latent_; }
  const nn::Mlp& encoder() const { return encoder_; }
  const nn::Mlp& decoder() const { return decoder_; }  // grads(): the last step's dL/dθ

  // One Adam step of both networks on L for the batch (obs x B, act x B), with ε drawn from rng. Returns L.
  float train_step(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action, Rng& rng);
  // The same step with ε given (latent x B): finite-difference tests hold it fixed.
  float train_step_with_noise(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                              const Eigen::Ref<const Matrix>& noise);
  // n decoded actions per state of obs (obs x B, B the training batch size) into *action (act x n·B), draw d of
  // state j in column d·B + j.
  void sample(const Eigen::Ref<const Matrix>& obs, int n, Rng& rng, Matrix* action);

  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  ActionBox box_;
  int obs_dim_, latent_;
  nn::Mlp encoder_, decoder_;
  nn::Adam encoder_opt_, decoder_opt_;
  nn::ThreadPool* pool_;
  // Workspace, sized once per batch size.
  Matrix encoder_input_, decoder_input_, noise_, mean_, std_, clamped_, grad_decoder_out_, grad_encoder_out_;
  Vector grad_scale_;
};

}  // namespace es
