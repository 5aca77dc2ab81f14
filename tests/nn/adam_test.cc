#include "common/nn/adam.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::random_matrix;

// The PyTorch update written out in double, one coordinate at a time.
struct ReferenceAdam {
  double lr, b1, b2, eps;
  Eigen::VectorXd m, v;
  int t = 0;
  void step(Eigen::VectorXd& p, const Eigen::VectorXd& g) {
    ++t;
    for (Eigen::Index i = 0; i < p.size(); ++i) {
      m[i] = b1 * m[i] + (1 - b1) * g[i];
      v[i] = b2 * v[i] + (1 - b2) * g[i] * g[i];
      const double m_hat = m[i] / (1 - std::pow(b1, t));
      const double v_hat = v[i] / (1 - std::pow(b2, t));
      p[i] -= lr * m_hat / (std::sqrt(v_hat) + eps);
    }
  }
};

TEST(Adam, FirstStepMovesEachCoordinateByLr) {
  // With m̂ = g and v̂ = g² after one step, the update is lr · g / (|g| + eps) ≈ lr · sign(g).
  Adam adam(3, AdamConfig{.lr = 0.1f});
  Vector p(3), g(3);
  p << 0.5f, -1.0f, 2.0f;
  g << 0.1f, -0.2f, 0.0f;
  adam.step(p, g);
  EXPECT_NEAR(p[0], 0.4f, 1e-6);
  EXPECT_NEAR(p[1], -0.9f, 1e-6);
  EXPECT_EQ(p[2], 2.0f);
  EXPECT_EQ(adam.steps(), 1);
}

TEST(Adam, MatchesReferenceTraceOverThreeSteps) {
  const AdamConfig config{.lr = 1e-2f, .beta1 = 0.8f, .beta2 = 0.99f, .eps = 1e-6f};
  // More than two of Adam's internal chunks, with a ragged tail.
  const int n = 2500;
  Rng rng(9);
  Vector p = random_matrix(rng, n, 1).col(0);
  Eigen::VectorXd p_ref = p.cast<double>();
  ReferenceAdam ref{config.lr, config.beta1, config.beta2, config.eps, Eigen::VectorXd::Zero(n),
                    Eigen::VectorXd::Zero(n)};
  Adam adam(n, config);
  for (int step = 1; step <= 3; ++step) {
    // Gradients of mixed scale, including exact zeros.
    Vector g = random_matrix(rng, n, 1, -1.0, 1.0).col(0);
    for (int i = 0; i < n; i += 7) g[i] *= 1e-3f;
    for (int i = 3; i < n; i += 11) g[i] = 0.0f;
    adam.step(p, g);
    ref.step(p_ref, g.cast<double>());
    EXPECT_EQ(adam.steps(), step);
    EXPECT_LT((adam.first_moment().cast<double>() - ref.m).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT(((adam.second_moment().cast<double>() - ref.v).array() / (ref.v.array() + 1e-12)).abs().maxCoeff(),
              1e-5);
    // Each step moves a coordinate by at most about lr, so 1e-6 absolute is a few float ulps of that.
    EXPECT_LT((p.cast<double>() - p_ref).cwiseAbs().maxCoeff(), 1e-6) << "step " << step;
  }
}

// The update runs on packets with a scalar tail; both must apply the same float operations. Coordinates with equal
// inputs (period 7, so that some sit in the tail for any packet size) must therefore stay bit-identical.
TEST(Adam, TailCoordinatesGetTheSameOperationsAsTheBody) {
  Rng rng(9);
  const int n = 16 * 5 + 7;
  Adam adam(n, AdamConfig{.lr = 1e-3f});
  auto periodic = [&] {
    const Vector period = random_matrix(rng, 7, 1);
    Vector x(n);
    for (int i = 0; i < n; ++i) x[i] = period[i % 7];
    return x;
  };
  Vector theta = periodic();
  const Vector start = theta.head(7);
  for (int t = 1; t <= 3; ++t) {
    const Vector g = periodic();
    adam.step(theta, g);
    for (int i = 7; i < n; ++i) {
      ASSERT_EQ(theta[i], theta[i % 7]) << "step " << t << ", coordinate " << i;
      ASSERT_EQ(adam.second_moment()[i], adam.second_moment()[i % 7]) << "step " << t << ", coordinate " << i;
    }
  }
  EXPECT_NE(theta.head(7), start);
}

TEST(Adam, MinimizesAQuadratic) {
  // f(p) = Σ a_i (p_i - c_i)² with curvatures spanning two orders of magnitude.
  const int n = 50;
  Rng rng(10);
  const Eigen::VectorXd a = (random_matrix(rng, n, 1, 0.1, 10.0).col(0)).cast<double>();
  const Eigen::VectorXd c = (random_matrix(rng, n, 1, -3.0, 3.0).col(0)).cast<double>();
  Vector p = Vector::Zero(n), g(n);
  Adam adam(n, AdamConfig{.lr = 0.02f});
  auto f = [&] { return (a.array() * (p.cast<double>() - c).array().square()).sum(); };
  const double initial = f();
  for (int s = 0; s < 3000; ++s) {
    g = (2.0 * a.array() * (p.cast<double>() - c).array()).cast<float>();
    adam.step(p, g);
  }
  EXPECT_LT(f(), initial * 1e-5);
  EXPECT_LT((p.cast<double>() - c).cwiseAbs().maxCoeff(), 1e-2);
}

// A gradient of 1e-37 makes m = 1e-38, below FLT_MIN: flushed to 0, so a parameter at 0 stays there (unflushed, it
// would move by lr · 1e-38 / eps ≈ 1e-33). Normal values beside it update as the reference does.
TEST(Adam, FlushesASubnormalFirstMomentToZero) {
  Adam adam(2, AdamConfig{.lr = 1e-3f});
  Vector p = Vector::Zero(2), g(2);
  g << 1e-37f, 0.5f;
  adam.step(p, g);
  EXPECT_EQ(adam.first_moment()[0], 0.0f);
  EXPECT_EQ(p[0], 0.0f);
  EXPECT_FLOAT_EQ(adam.first_moment()[1], 0.05f);
  EXPECT_NEAR(p[1], -1e-3f, 1e-8);
}

// Shared over a pool, every part updates whole packets of its own: the same bits as on one thread, and each
// worker flushes subnormals as the caller does (the mode is per thread; a worker's own is IEEE's).
TEST(Adam, APoolGivesTheSameBitsAndFlushesOnEveryThread) {
  Rng rng(14);
  const Eigen::Index n = 1000 + 7;
  const Vector start = random_matrix(rng, n, 1).col(0);
  for (const int threads : {2, 3}) {
    ThreadPool pool(threads);
    Adam alone(static_cast<int>(n)), shared(static_cast<int>(n));
    Vector p_alone = start, p_shared = start;
    for (int t = 0; t < 3; ++t) {
      Vector g = random_matrix(rng, n, 1).col(0);
      g[n - 1] = 1e-37f;  // in the last part's share
      alone.step(p_alone, g);
      shared.step(p_shared, g, &pool);
      ASSERT_TRUE((p_shared.array() == p_alone.array()).all()) << threads << " threads, step " << t;
      ASSERT_TRUE((shared.first_moment().array() == alone.first_moment().array()).all());
      ASSERT_TRUE((shared.second_moment().array() == alone.second_moment().array()).all());
      EXPECT_EQ(shared.first_moment()[n - 1], 0.0f) << threads << " threads";
    }
  }
}

TEST(Adam, RejectsWrongSizes) {
  Adam adam(4);
  Vector p(4), g(3);
  EXPECT_THROW(adam.step(p, g), std::invalid_argument);
  EXPECT_EQ(adam.steps(), 0);
}

TEST(Adam, SaveLoadResumesBitExactly) {
  const int n = 1100;
  Rng rng(12);
  Vector p = random_matrix(rng, n, 1).col(0);
  Adam adam(n, AdamConfig{.lr = 1e-3f});
  for (int s = 0; s < 3; ++s) adam.step(p, random_matrix(rng, n, 1).col(0));
  std::stringstream ss;
  adam.save(ss);

  Adam resumed(n, AdamConfig{.lr = 1e-3f});
  resumed.load(ss);
  EXPECT_EQ(resumed.steps(), 3);
  EXPECT_EQ(resumed.first_moment(), adam.first_moment());
  EXPECT_EQ(resumed.second_moment(), adam.second_moment());
  Vector p2 = p;
  const Vector g = random_matrix(rng, n, 1).col(0);
  adam.step(p, g);
  resumed.step(p2, g);
  EXPECT_EQ(p2, p);
}

TEST(Adam, LoadRefusesWrongSizeCorruptionAndTruncation) {
  Adam adam(10);
  Vector p = Vector::Ones(10);
  adam.step(p, Vector::Constant(10, 0.5f));
  std::stringstream ss;
  adam.save(ss);
  const std::string bytes = ss.str();

  Adam other(11);
  std::istringstream wrong_size(bytes);
  try {
    other.load(wrong_size);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 11 parameters, found 10"), std::string::npos) << e.what();
  }
  EXPECT_EQ(other.steps(), 0);

  std::string corrupt = bytes;
  corrupt[bytes.size() - 10] ^= 0x01;  // inside the second moment
  Adam target(10);
  std::istringstream corrupt_in(corrupt);
  EXPECT_THROW(target.load(corrupt_in), std::runtime_error);
  EXPECT_EQ(target.steps(), 0);
  EXPECT_EQ(target.first_moment(), Vector::Zero(10));

  std::istringstream truncated(bytes.substr(0, bytes.size() - 1));
  EXPECT_THROW(target.load(truncated), std::runtime_error);
}

TEST(PolyakUpdate, ExactValues) {
  // Binary fractions keep every product and sum exact in float.
  Vector target(4), source(4);
  target << 1.0f, -2.0f, 0.5f, 8.0f;
  source << 3.0f, 2.0f, 0.5f, 0.0f;
  polyak_update(target, source, 0.25f);
  Vector want(4);
  want << 1.5f, -1.0f, 0.5f, 6.0f;
  EXPECT_EQ(target, want);
}

TEST(PolyakUpdate, EndpointsAndFormula) {
  Rng rng(13);
  const Vector source = random_matrix(rng, 300, 1).col(0);
  const Vector start = random_matrix(rng, 300, 1).col(0);
  Vector t = start;
  polyak_update(t, source, 0.0f);
  EXPECT_EQ(t, start);
  polyak_update(t, source, 1.0f);
  EXPECT_EQ(t, source);
  t = start;
  const float tau = 0.005f;
  polyak_update(t, source, tau);
  // Within a few ulps: the compiler may fuse the multiply-adds differently here and in the library.
  for (int i = 0; i < 300; ++i) EXPECT_FLOAT_EQ(t[i], (1.0f - tau) * start[i] + tau * source[i]);
  Vector short_source(299);
  EXPECT_THROW(polyak_update(t, short_source, tau), std::invalid_argument);
}

TEST(PolyakUpdate, APoolGivesTheSameBits) {
  Rng rng(15);
  const Vector source = random_matrix(rng, 1007, 1).col(0);
  const Vector start = random_matrix(rng, 1007, 1).col(0);
  Vector alone = start;
  polyak_update(alone, source, 0.005f);
  for (const int threads : {2, 3}) {
    ThreadPool pool(threads);
    Vector shared = start;
    polyak_update(shared, source, 0.005f, &pool);
    EXPECT_TRUE((shared.array() == alone.array()).all()) << threads << " threads";
  }
}

TEST(PolyakUpdate, AcceptsMlpStyleMaps) {
  std::vector<float> target_buf = {0.0f, 4.0f}, source_buf = {4.0f, 0.0f};
  polyak_update(Eigen::Map<Vector>(target_buf.data(), 2), Eigen::Map<const Vector>(source_buf.data(), 2), 0.5f);
  EXPECT_EQ(target_buf, (std::vector<float>{2.0f, 2.0f}));
}

}  // namespace
}  // namespace es::nn
