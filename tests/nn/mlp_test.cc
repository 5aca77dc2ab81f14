#include "common/nn/mlp.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <gtest/gtest.h>

#include "common/nn/adam.h"
#include "common/nn/loss.h"
#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::all_indices;
using testing::check_gradient;
using testing::GradCheck;
using testing::probe;
using testing::random_matrix;

TEST(MlpSpec, ParameterCountAndName) {
  const MlpSpec spec{11, {256, 256}, 3};
  EXPECT_EQ(parameter_count(spec), 11 * 256 + 256 + 256 * 256 + 256 + 256 * 3 + 3);
  EXPECT_EQ(parameter_count(MlpSpec{5, {}, 2}), 12);
  EXPECT_EQ(to_string(spec), "11-256-256-3");
  EXPECT_EQ(to_string(MlpSpec{5, {}, 2}), "5-2");
}

TEST(MlpSpec, InvalidDimensionsThrow) {
  EXPECT_THROW(parameter_count(MlpSpec{0, {4}, 1}), std::invalid_argument);
  EXPECT_THROW(parameter_count(MlpSpec{3, {4, -1}, 1}), std::invalid_argument);
  EXPECT_THROW(Mlp(MlpSpec{3, {4}, 0}), std::invalid_argument);
  EXPECT_THROW(parameter_count(MlpSpec{100000, {100000}, 1}), std::invalid_argument);  // over INT_MAX
}

TEST(Mlp, LayerViewsTileTheFlatBuffer) {
  Mlp mlp(MlpSpec{3, {5, 4}, 2});
  ASSERT_EQ(mlp.num_layers(), 3);
  ASSERT_EQ(mlp.num_params(), 3 * 5 + 5 + 5 * 4 + 4 + 4 * 2 + 2);
  const float* base = mlp.params().data();
  const float* gbase = mlp.grads().data();
  Eigen::Index offset = 0;
  const int dims[] = {3, 5, 4, 2};
  for (int l = 0; l < 3; ++l) {
    EXPECT_EQ(mlp.weight(l).rows(), dims[l + 1]);
    EXPECT_EQ(mlp.weight(l).cols(), dims[l]);
    EXPECT_EQ(mlp.weight(l).data(), base + offset);
    EXPECT_EQ(mlp.weight_grad(l).data(), gbase + offset);
    offset += dims[l] * dims[l + 1];
    EXPECT_EQ(mlp.bias(l).size(), dims[l + 1]);
    EXPECT_EQ(mlp.bias(l).data(), base + offset);
    EXPECT_EQ(mlp.bias_grad(l).data(), gbase + offset);
    offset += dims[l + 1];
  }
  EXPECT_EQ(offset, mlp.num_params());
  // Column-major: W(r, c) sits at r + c * rows.
  mlp.weight(1)(2, 3) = 42.0f;
  EXPECT_EQ(mlp.params()[3 * 5 + 5 + 2 + 3 * 4], 42.0f);
  EXPECT_THROW(mlp.weight(3), std::out_of_range);
}

TEST(Mlp, ForwardMatchesHandComputation) {
  Mlp mlp(MlpSpec{2, {3}, 2, Activation::kRelu, Activation::kTanh});
  mlp.weight(0) << 1, -1, 0.5, 2, -1, 0;
  mlp.bias(0) << 0.1f, -0.2f, 0.3f;
  mlp.weight(1) << 1, 0, -1, 0.5, 0.25, 2;
  mlp.bias(1) << 0.0f, -0.5f;
  Matrix x(2, 2);
  x << 1, -2, 0.5, 1;
  const Matrix& y = mlp.forward(x);
  for (int b = 0; b < 2; ++b) {
    const Eigen::VectorXd xb = x.col(b).cast<double>();
    const Eigen::VectorXd h =
        (mlp.weight(0).cast<double>() * xb + mlp.bias(0).cast<double>()).cwiseMax(0.0);
    const Eigen::VectorXd out = (mlp.weight(1).cast<double>() * h + mlp.bias(1).cast<double>()).array().tanh();
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(y(i, b), out[i], 1e-6);
  }
}

TEST(Mlp, InitDefaultBoundsAndStatistics) {
  Mlp mlp(MlpSpec{11, {256, 256}, 3});
  Rng rng(7);
  mlp.init_default(rng);
  const int fan_in[] = {11, 256, 256};
  for (int l = 0; l < 3; ++l) {
    const double bound = 1.0 / std::sqrt(fan_in[l]);
    const auto w = mlp.weight(l).cast<double>().array();
    const auto b = mlp.bias(l).cast<double>().array();
    EXPECT_LE(w.abs().maxCoeff(), bound) << "layer " << l;
    EXPECT_LE(b.abs().maxCoeff(), bound) << "layer " << l;
    // U(-a, a) has mean 0 and variance a²/3; allow several standard errors.
    const double n = static_cast<double>(w.size());
    const double mean = w.mean();
    const double var = (w - mean).square().mean();
    EXPECT_NEAR(mean, 0.0, 5.0 * bound / std::sqrt(3.0 * n)) << "layer " << l;
    EXPECT_NEAR(var / (bound * bound / 3.0), 1.0, 5.0 * std::sqrt(0.8 / n) + 0.01) << "layer " << l;
    // Spread across the range, not clustered: the extremes come near ±bound.
    EXPECT_GT(w.maxCoeff(), 0.95 * bound);
    EXPECT_LT(w.minCoeff(), -0.95 * bound);
  }
}

TEST(Mlp, InitIsDeterministicPerSeed) {
  const MlpSpec spec{6, {32, 32}, 2};
  Mlp a(spec), b(spec), c(spec);
  Rng ra(123), rb(123), rc(124);
  a.init_default(ra);
  b.init_default(rb);
  c.init_default(rc);
  EXPECT_EQ(a.params(), b.params());
  EXPECT_NE(a.params(), c.params());
}

TEST(Mlp, CopiesAreDeepAndIndependent) {
  Mlp a(MlpSpec{4, {8}, 2, Activation::kTanh});
  Rng rng(5);
  a.init_default(rng);
  const Matrix x = random_matrix(rng, 4, 3);
  const Matrix ya = a.forward(x);

  Mlp b = a;
  EXPECT_NE(b.params().data(), a.params().data());
  EXPECT_EQ(b.weight(0).data(), b.params().data());
  EXPECT_EQ(b.forward(x), ya);
  b.params().setZero();
  EXPECT_EQ(a.forward(x), ya);

  Mlp c(MlpSpec{1, {}, 1});
  c = a;
  EXPECT_EQ(c.spec(), a.spec());
  EXPECT_EQ(c.bias(1).data(), c.params().data() + (4 * 8 + 8 + 8 * 2));
  EXPECT_EQ(c.forward(x), ya);
}

TEST(Mlp, RejectsWrongShapes) {
  Mlp mlp(MlpSpec{4, {8}, 2});
  EXPECT_THROW(mlp.backward(Matrix::Zero(2, 3)), std::logic_error);
  EXPECT_THROW(mlp.forward(Matrix::Zero(5, 3)), std::invalid_argument);
  mlp.forward(Matrix::Zero(4, 3));
  EXPECT_THROW(mlp.backward(Matrix::Zero(2, 4)), std::invalid_argument);
  EXPECT_THROW(mlp.backward(Matrix::Zero(3, 3)), std::invalid_argument);
}

// For y = W x + b and L = Σ r ⊙ y: dW = r xᵀ, db = Σ_batch r, dx = Wᵀ r — a check that catches transposes exactly.
TEST(Mlp, LinearLayerGradientsMatchClosedForm) {
  Mlp mlp(MlpSpec{5, {}, 3});
  Rng rng(11);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 5, 7);
  const Matrix r = random_matrix(rng, 3, 7);
  mlp.forward(x);
  const Matrix dx = mlp.backward(r);
  const Eigen::MatrixXd rd = r.cast<double>(), xd = x.cast<double>();
  EXPECT_LT((mlp.weight_grad(0).cast<double>() - rd * xd.transpose()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((mlp.bias_grad(0).cast<double>() - rd.rowwise().sum()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((dx.cast<double>() - mlp.weight(0).cast<double>().transpose() * rd).cwiseAbs().maxCoeff(), 1e-5);

  // And numerically: the function is linear, so central differences are exact up to rounding.
  const Eigen::VectorXd analytic = mlp.grads().cast<double>();
  auto f = [&] { return probe(mlp.forward(x), r); };
  check_gradient(mlp.params().data(), analytic, all_indices(mlp.num_params()), f,
                 GradCheck{.eps = 1e-2f, .atol = 2e-4, .rtol = 1e-4});
}

struct GradCase {
  MlpSpec spec;
  int batch;
  GradCheck check;
};

void check_mlp_gradients(const GradCase& c, uint64_t seed) {
  Mlp mlp(c.spec);
  Rng rng(seed);
  mlp.init_default(rng);
  // Larger weights than the default make every layer's nonlinearity matter to the check.
  mlp.params() *= 2.0f;
  Matrix x = random_matrix(rng, c.spec.input_dim, c.batch, -2.0, 2.0);
  const Matrix r = random_matrix(rng, c.spec.output_dim, c.batch);
  mlp.forward(x);
  const Eigen::VectorXd dx = mlp.backward(r).cast<double>().reshaped();
  const Eigen::VectorXd dtheta = mlp.grads().cast<double>();
  ASSERT_GT(dtheta.cwiseAbs().maxCoeff(), 1e-2);
  auto f = [&] { return probe(mlp.forward(x), r); };

  const auto params = check_gradient(mlp.params().data(), dtheta, all_indices(mlp.num_params()), f, c.check);
  EXPECT_GE(params.checked, mlp.num_params() * 9 / 10) << "too many coordinates skipped at kinks";
  const auto inputs = check_gradient(x.data(), dx, all_indices(x.size()), f, c.check);
  EXPECT_GE(inputs.checked, static_cast<int>(x.size()) * 9 / 10);
}

TEST(Mlp, TanhNetworkGradientsMatchFiniteDifferences) {
  check_mlp_gradients({MlpSpec{4, {16, 16}, 3, Activation::kTanh}, 5, GradCheck{}}, 21);
}

TEST(Mlp, EluNetworkWithTanhOutputGradientsMatchFiniteDifferences) {
  check_mlp_gradients({MlpSpec{6, {12, 10, 8}, 2, Activation::kElu, Activation::kTanh}, 4, GradCheck{}}, 22);
}

TEST(Mlp, ReluNetworkGradientsMatchFiniteDifferences) {
  // Piecewise linear: away from kinks the differences are exact, so the tolerance can be tight.
  check_mlp_gradients(
      {MlpSpec{5, {20, 20}, 2}, 6, GradCheck{.eps = 2e-3f, .atol = 5e-4, .rtol = 2e-3, .kink_tol = 1e-5}}, 23);
}

TEST(Mlp, BatchOfOneGradientsMatchFiniteDifferences) {
  check_mlp_gradients({MlpSpec{3, {24}, 2, Activation::kTanh}, 1, GradCheck{}}, 24);
}

// Wide enough that every product takes the packed GEMM path with several register tiles.
TEST(Mlp, WideNetworkGradientsMatchFiniteDifferencesOnSubset) {
  const MlpSpec spec{9, {64, 64}, 2, Activation::kTanh};
  Mlp mlp(spec);
  Rng rng(25);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 9, 40, -2.0, 2.0);
  const Matrix r = random_matrix(rng, 2, 40);
  mlp.forward(x);
  mlp.backward(r);
  const Eigen::VectorXd dtheta = mlp.grads().cast<double>();
  std::vector<Eigen::Index> subset;
  for (int i = 0; i < 300; ++i) subset.push_back(static_cast<Eigen::Index>(rng.below(mlp.num_params())));
  auto f = [&] { return probe(mlp.forward(x), r); };
  const auto result = check_gradient(mlp.params().data(), dtheta, subset, f, GradCheck{.atol = 3e-3});
  EXPECT_EQ(result.checked, 300);
}

TEST(Mlp, BackwardOverwritesRatherThanAccumulates) {
  Mlp mlp(MlpSpec{3, {8}, 2, Activation::kTanh});
  Rng rng(31);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 3, 4);
  const Matrix r = random_matrix(rng, 2, 4);
  mlp.forward(x);
  mlp.backward(r);
  const Vector once = mlp.grads();
  mlp.grads().setConstant(123.0f);
  mlp.forward(x);
  mlp.backward(r);
  EXPECT_EQ(Vector(mlp.grads()), once);
}

TEST(Mlp, InputGradientWithoutParamGradsLeavesGradsUntouched) {
  Mlp mlp(MlpSpec{6, {16, 16}, 1, Activation::kRelu});
  Rng rng(32);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 6, 9);
  const Matrix r = random_matrix(rng, 1, 9);
  mlp.forward(x);
  const Matrix dx_full = mlp.backward(r, true);
  mlp.grads().setConstant(-7.0f);
  mlp.forward(x);
  const Matrix dx_only = mlp.backward(r, false);
  EXPECT_EQ(dx_only, dx_full);
  EXPECT_TRUE((mlp.grads().array() == -7.0f).all());
}

TEST(Mlp, BackwardReturnsTheInputRowsAskedFor) {
  Mlp mlp(MlpSpec{20, {32, 32}, 1, Activation::kRelu});
  Rng rng(35);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 20, 40);
  const Matrix r = random_matrix(rng, 1, 40);
  mlp.forward(x);
  const Matrix full = mlp.backward(r);
  const Vector grads = mlp.grads();
  for (int first : {17, 3, 20, 0}) {
    mlp.forward(x);
    const Matrix rows = mlp.backward(r, true, first);
    ASSERT_EQ(rows.rows(), 20 - first);
    // Fewer rows may take another kernel, so equal up to rounding.
    if (first < 20) {
      EXPECT_LT((rows - full.bottomRows(20 - first)).cwiseAbs().maxCoeff(), 1e-6f) << first;
    }
    EXPECT_EQ(Vector(mlp.grads()), grads);
  }
  mlp.grads().setZero();
  mlp.forward(x);
  mlp.backward_params(r);
  EXPECT_EQ(Vector(mlp.grads()), grads);
  EXPECT_THROW(mlp.backward(r, true, 21), std::invalid_argument);
  EXPECT_THROW(mlp.backward(r, true, -1), std::invalid_argument);
}

// Threads share each layer's products by columns or whole packets of rows, so the bits cannot depend on how many
// there are — widths off every packet and tile multiple included.
TEST(Mlp, ThreadsGiveBitIdenticalResults) {
  const MlpSpec spec{23, {70, 37}, 3, Activation::kElu, Activation::kTanh};
  Rng rng(36);
  Mlp reference(spec);
  reference.init_default(rng);
  const Matrix x = random_matrix(rng, 23, 101);
  const Matrix r = random_matrix(rng, 3, 101);
  const Matrix y = reference.forward(x);
  const Matrix dx = reference.backward(r, true, 5);
  const Vector grads = reference.grads();
  for (int threads : {2, 3}) {
    ThreadPool pool(threads);
    Mlp mlp = reference;
    mlp.set_thread_pool(&pool);
    EXPECT_EQ(mlp.forward(x), y) << threads << " threads";
    EXPECT_EQ(mlp.backward(r, true, 5), dx) << threads << " threads";
    EXPECT_EQ(Vector(mlp.grads()), grads) << threads << " threads";
  }
}

TEST(Mlp, BatchSizeChangesAreHandled) {
  Mlp mlp(MlpSpec{3, {32}, 2, Activation::kTanh});
  Rng rng(33);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 3, 50);
  const Matrix full = mlp.forward(x);
  // Each column is an independent sample, whatever the batch it arrives in.
  for (int b : {1, 7, 50}) {
    const Matrix part = mlp.forward(x.leftCols(b));
    EXPECT_LT((part - full.leftCols(b)).cwiseAbs().maxCoeff(), 1e-6f) << "batch " << b;
  }
}

TEST(Mlp, ForwardViewTrainsLikeForward) {
  Mlp mlp(MlpSpec{7, {24}, 2, Activation::kRelu});
  Rng rng(37);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 7, 30);
  const Matrix r = random_matrix(rng, 2, 30);
  const Matrix y = mlp.forward(x);
  mlp.backward(r);
  const Vector grads = mlp.grads();
  EXPECT_EQ(mlp.forward_view(x), y);
  mlp.backward(r);
  EXPECT_EQ(Vector(mlp.grads()), grads);
  const Matrix wrong = Matrix::Zero(6, 30);
  EXPECT_THROW(mlp.forward_view(wrong), std::invalid_argument);
}

TEST(Mlp, ForwardAcceptsAViewOfItsOwnOutput) {
  Mlp mlp(MlpSpec{4, {16}, 4, Activation::kTanh});
  Rng rng(34);
  mlp.init_default(rng);
  const Matrix x = random_matrix(rng, 4, 8);
  const Matrix y = mlp.forward(x);
  Mlp copy = mlp;
  const Matrix want = copy.forward(y.leftCols(3));
  // A new batch size reallocates the buffers that the argument points into; the input must be copied first.
  EXPECT_EQ(mlp.forward(mlp.forward(x).leftCols(3)), want);
}

double fit_sine(Activation hidden, int steps) {
  Mlp mlp(MlpSpec{1, {64, 64}, 1, hidden});
  Rng rng(41);
  mlp.init_default(rng);
  Adam adam(mlp.num_params(), AdamConfig{.lr = 3e-3f});
  const int batch = 128;
  Matrix x(1, batch), y(1, batch), grad(1, batch);
  for (int i = 0; i < batch; ++i) {
    x(0, i) = -2.0f + 4.0f * static_cast<float>(i) / (batch - 1);
    y(0, i) = std::sin(x(0, i));
  }
  const double initial = mse_loss(mlp.forward(x), y, grad);
  for (int s = 0; s < steps; ++s) {
    mse_loss(mlp.forward(x), y, grad);
    mlp.backward(grad);
    adam.step(mlp.params(), mlp.grads());
  }
  return initial / mse_loss(mlp.forward(x), y, grad);
}

TEST(Mlp, LearnsSineWithTanh) { EXPECT_GT(fit_sine(Activation::kTanh, 1500), 100.0); }
TEST(Mlp, LearnsSineWithRelu) { EXPECT_GT(fit_sine(Activation::kRelu, 1500), 100.0); }

}  // namespace
}  // namespace es::nn
