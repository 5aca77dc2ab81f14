// Checks that the training hot loop — one network's step, and whole TD3, SAC and REDQ updates — allocates nothing
// once warmed up. Counting operator new would miss Eigen,
// which allocates through std::malloc, so this test binary interposes the C allocator itself (glibc forwards to
// its __libc_* entry points) and counts calls made while a counter is armed.

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/adam.h"
#include "common/nn/loss.h"
#include "common/nn/mlp.h"
#include "common/policy.h"
#include "learner/sac.h"
#include "learner/td3.h"
#include "tests/nn/test_util.h"

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocations{0};
}  // namespace

// Sanitizers bring their own malloc, which an interposer here would bypass.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define ES_NN_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ES_NN_SANITIZED 1
#endif

#if defined(__GLIBC__) && !defined(ES_NN_SANITIZED)
#define ES_NN_COUNT_MALLOC 1

namespace {
void note_allocation() {
  if (g_armed.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* ptr, size_t size);
void* __libc_memalign(size_t alignment, size_t size);

void* malloc(size_t size) noexcept {
  note_allocation();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) noexcept {
  note_allocation();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, size_t size) noexcept {
  note_allocation();
  return __libc_realloc(ptr, size);
}
void* aligned_alloc(size_t alignment, size_t size) noexcept {
  note_allocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) noexcept {
  note_allocation();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
#endif

namespace es::nn {
namespace {

using testing::random_matrix;

// Counts allocations from construction until count(); not reentrant.
class AllocationCounter {
 public:
  AllocationCounter() {
    g_allocations.store(0);
    g_armed.store(true);
  }
  ~AllocationCounter() { g_armed.store(false); }
  long count() {
    g_armed.store(false);
    return g_allocations.load();
  }
};

class NoAlloc : public ::testing::Test {
 protected:
  void SetUp() override {
#if !defined(ES_NN_COUNT_MALLOC)
    GTEST_SKIP() << "malloc interposition needs glibc and no sanitizer";
#endif
  }
};

TEST_F(NoAlloc, CounterSeesEigenAndNewAllocations) {
  // Without this, a broken interposer would make every zero-allocation check below pass vacuously.
  AllocationCounter counter;
  const Matrix m(64, 64);
  const auto v = std::make_unique<std::vector<int>>(100);
  EXPECT_GE(counter.count(), 2);
}

// One critic-style training step: forward, MSE, backward with parameter gradients, Adam, Polyak.
void check_training_step(const MlpSpec& spec, int batch, ThreadPool* pool = nullptr) {
  Mlp online(spec), target(spec);
  online.set_thread_pool(pool);
  target.set_thread_pool(pool);
  Rng rng(1);
  online.init_default(rng);
  target = online;
  Adam adam(online.num_params());
  const Matrix x = random_matrix(rng, spec.input_dim, batch);
  const Matrix y = random_matrix(rng, spec.output_dim, batch);
  Matrix grad(spec.output_dim, batch);
  auto step = [&] {
    target.forward(x);
    mse_loss(online.forward(x), y, grad);
    online.backward(grad, true);
    online.backward(grad, false);
    online.backward_params(grad);
    adam.step(online.params(), online.grads());
    polyak_update(target.params(), online.params(), 0.005f);
  };
  step();  // warm-up: sizes the batch buffers

  AllocationCounter counter;
  for (int i = 0; i < 3; ++i) step();
  EXPECT_EQ(counter.count(), 0) << to_string(spec) << " at batch " << batch;
}

TEST_F(NoAlloc, CriticStepAtBatch256) { check_training_step(MlpSpec{23, {256, 256}, 1}, 256); }
TEST_F(NoAlloc, ActorStepAtBatch256) {
  check_training_step(MlpSpec{17, {256, 256}, 6, Activation::kRelu, Activation::kTanh}, 256);
}
TEST_F(NoAlloc, WideEluStepAtBatch512) { check_training_step(MlpSpec{64, {400, 300}, 8, Activation::kElu}, 512); }
TEST_F(NoAlloc, CriticStepOnTwoThreads) {
  ThreadPool pool(2);
  check_training_step(MlpSpec{23, {256, 256}, 1}, 256, &pool);
}
TEST_F(NoAlloc, InferenceAtBatch1) { check_training_step(MlpSpec{17, {256, 256}, 6}, 1); }

TEST_F(NoAlloc, ChangingBatchSizeReallocatesOnlyOnce) {
  Mlp mlp(MlpSpec{8, {128}, 2});
  Rng rng(2);
  mlp.init_default(rng);
  const Matrix a = random_matrix(rng, 8, 64), b = random_matrix(rng, 8, 32);
  const Matrix grad = random_matrix(rng, 2, 32);
  mlp.forward(a);
  {
    AllocationCounter counter;
    mlp.forward(b);
    EXPECT_GT(counter.count(), 0) << "a new batch size must resize the buffers";
  }
  AllocationCounter counter;
  mlp.forward(b);
  mlp.backward(grad);
  EXPECT_EQ(counter.count(), 0);
}

// Whole agent updates at a fixed batch size, on one and on two threads: the learner's hot loop end to end.
TransitionBatch random_batch(Rng& rng, int obs_dim, int act_dim, int batch) {
  TransitionBatch b;
  b.resize(obs_dim, act_dim, batch);
  for (Matrix* m : {&b.obs, &b.next_obs, &b.action, &b.reward}) *m = random_matrix(rng, m->rows(), m->cols());
  b.terminated.setZero();
  b.truncated.setZero();
  return b;
}

void check_updates(Agent& agent, int obs_dim, int act_dim, const char* what) {
  Rng rng(3);
  const TransitionBatch batch = random_batch(rng, obs_dim, act_dim, 256);
  // Warm-up: sizes every buffer, on updates with and without the (delayed) actor step.
  for (int i = 0; i < 4; ++i) agent.update(batch);
  AllocationCounter counter;
  for (int i = 0; i < 6; ++i) agent.update(batch);
  EXPECT_EQ(counter.count(), 0) << what;
}

ActionBox unit_box(int dim) {
  const std::vector<double> lo(dim, -1.0), hi(dim, 1.0);
  return ActionBox(lo, hi);
}

TEST_F(NoAlloc, PolicyWithNormalizedInputsActs) {
  const std::vector<double> lo(6, -1.0), hi(6, 1.0);
  Policy policy(deterministic_policy_spec(17, 6, {256, 256}), ActionBox(lo, hi));
  policy.normalize_inputs(Vector::Constant(17, 0.5f), Vector::Constant(17, 2.0f));  // TD3+BC's state map
  std::vector<double> obs(17, 0.25), action(6);
  policy.act(obs, action);
  AllocationCounter counter;
  for (int i = 0; i < 5; ++i) policy.act(obs, action);
  EXPECT_EQ(counter.count(), 0);
}

TEST_F(NoAlloc, Td3Update) {
  for (int threads : {1, 2}) {
    for (int critics : {2, 3}) {
      for (auto [bc_alpha, cql] : {std::pair{0.0f, 0.0f}, std::pair{2.5f, 0.0f}, std::pair{2.5f, 5.0f}}) {
        Td3Config c;  // TD3, TD3+BC, CQL(TD3+BC)
        c.critics = critics;
        c.threads = threads;
        c.bc_alpha = bc_alpha;
        c.cql.weight = cql;
        Td3 agent(11, unit_box(3), c, 1);
        check_updates(agent, 11, 3, ("td3, " + std::to_string(critics) + " critics, bc-alpha " +
                                     std::to_string(bc_alpha) + ", cql " + std::to_string(cql) + ", threads " +
                                     std::to_string(threads)).c_str());
      }
    }
  }
}

TEST_F(NoAlloc, SacSacBcCqlMcqAndRedqUpdate) {
  for (int threads : {1, 2}) {
    for (auto [critics, subset, bc_alpha, cql] : {std::tuple{2, 0, 0.0f, 0.0f}, std::tuple{5, 2, 0.0f, 0.0f},
                                                  std::tuple{2, 0, 2.5f, 0.0f}, std::tuple{2, 0, 2.5f, 5.0f},
                                                  std::tuple{3, 0, 0.0f, 0.0f}}) {
      SacConfig c;
      c.critics = critics;
      c.target_subset = subset;
      c.policy_delay = subset > 0 ? 2 : 1;
      c.bc_alpha = bc_alpha;  // SAC+BC
      c.cql.weight = cql;     // with CQL's penalty
      c.mcq.lambda = critics == 3 ? 0.7f : 1.0f;  // MCQ, its actor on the critics' minimum
      c.actor_on_min = critics == 3;
      if (critics == 3) c.head = kRlkitLimits;
      c.vae.hidden = {64, 64};
      c.threads = threads;
      Sac agent(11, unit_box(3), c, 1);
      check_updates(agent, 11, 3,
                    ("sac, " + std::to_string(critics) + " critics, threads " + std::to_string(threads)).c_str());
    }
  }
}

}  // namespace
}  // namespace es::nn
