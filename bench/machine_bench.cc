// machine_bench: the limits the learner's figures are read against, measured on this machine in the run itself.
//   fma_peak  multiply-adds on the build's widest float packet (Eigen's, AVX-512 here) in 12 independent chains,
//             nothing else: the core's FMA throughput at the clock it holds under that load; with --threads N,
//             N threads at once, since the clock of one core alone is not that of all of them busy.
//   gemm      es::nn::Gemm on one thread for the three products of a 256-wide hidden layer at batch 256 (the
//             forward with its bias and ReLU, the backward through ReLU, the weight gradient): its rate against
//             fma_peak is our kernel's efficiency, apart from the update's other work and its threads' waits.
// One JSON line per probe and round (bench/perf.py takes the medians).

#include <CLI/CLI.hpp>

#include <numeric>
#include <thread>
#include <vector>

#include "bench/bench_util.h"
#include "common/nn/gemm.h"

namespace {

// The packet es::nn's kernels compute the learner's products on.
using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacketSize = Eigen::internal::packet_traits<float>::size;

// Where the chains' result goes, so that the compiler cannot drop them.
volatile float g_chains_sum = 0;

// Enough chains to cover the FMA latency on both of a core's FMA ports; few enough to stay in registers.
constexpr int kChains = 12;

// GFLOP/s of `seconds` of chained multiply-adds (2 flops per lane each).
double fma_rate(double seconds) {
  using namespace Eigen::internal;
  Packet acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = pset1<Packet>(1.0f + 1e-3f * static_cast<float>(c));
  // x ← 0.999999·x + 1e-7 stays near 1: no overflow, no subnormals.
  const Packet scale = pset1<Packet>(0.999999f), shift = pset1<Packet>(1e-7f);
  constexpr int64_t kBlock = 1 << 16;
  int64_t blocks = 0;
  const auto start = es::bench::Clock::now();
  double elapsed = 0;
  do {
    for (int64_t i = 0; i < kBlock; ++i) {
      for (int c = 0; c < kChains; ++c) acc[c] = pmadd(acc[c], scale, shift);
    }
    ++blocks;
    elapsed = es::bench::seconds_since(start);
  } while (elapsed < seconds);
  float sum = 0;
  for (int c = 0; c < kChains; ++c) sum += predux(acc[c]);
  g_chains_sum = sum;
  return static_cast<double>(blocks * kBlock * kChains * kPacketSize * 2) / elapsed * 1e-9;
}

void fma_peak(int threads, double seconds) {
  std::vector<double> rates(static_cast<size_t>(threads));
  std::vector<std::thread> others;
  for (int t = 1; t < threads; ++t) others.emplace_back([&rates, t, seconds] { rates[t] = fma_rate(seconds); });
  rates[0] = fma_rate(seconds);
  for (std::thread& t : others) t.join();
  es::bench::JsonLine()
      .add("probe", "fma_peak")
      .add("threads", threads)
      .add("packet_floats", kPacketSize)
      .add("gflop_per_s", std::accumulate(rates.begin(), rates.end(), 0.0))
      .print();
}

void gemm(double seconds) {
  using es::nn::Epilogue;
  using es::nn::Gemm;
  using es::nn::Matrix;
  using es::nn::Vector;
  constexpr int kWidth = 256, kBatch = 256;
  const Matrix weights = Matrix::Random(kWidth, kWidth), inputs = Matrix::Random(kWidth, kBatch);
  const Matrix post = Matrix::Random(kWidth, kBatch).cwiseMax(0.0f);  // a ReLU layer's output
  const Vector bias = Vector::Random(kWidth);
  Matrix out(kWidth, kBatch);
  struct Product {
    const char* name;
    Gemm::Op op;
    Epilogue epilogue;
  };
  const Product products[] = {
      {"forward W x + b, relu", Gemm::Op::kNN, Epilogue::bias_activation(es::nn::Activation::kRelu, bias.data())},
      {"backward W' d * relu'", Gemm::Op::kTN, Epilogue::activation_grad(es::nn::Activation::kRelu, post)},
      {"weight gradient d x'", Gemm::Op::kNT, Epilogue::assign()},
  };
  for (const Product& p : products) {
    const Gemm product(p.op, kWidth, kBatch, kWidth);
    Vector workspace(std::max<Eigen::Index>(1, product.workspace_size()));
    auto run = [&] { product.run(weights, inputs, out, p.epilogue, workspace.data()); };
    const int64_t n = es::bench::calibrate(run, seconds);
    const double s = es::bench::time_loop(run, n);
    es::bench::JsonLine()
        .add("probe", "gemm")
        .add("product", p.name)
        .add("gflop_per_s", 2.0 * kWidth * kWidth * kBatch * static_cast<double>(n) / s * 1e-9)
        .print();
  }
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 1;
  double seconds = 0.2;
  int repeats = 1;
  CLI::App app{"machine_bench: FMA peak and our GEMM's rate on this machine"};
  app.add_option("--threads", threads, "Threads for fma_peak (gemm runs on one)")->check(CLI::PositiveNumber);
  app.add_option("--seconds", seconds, "Timed seconds per probe and round")->capture_default_str();
  app.add_option("--repeats", repeats, "Rounds")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  for (int r = 0; r < repeats; ++r) {
    for (int t = 1; t <= threads; ++t) fma_peak(t, seconds);
    gemm(seconds);
  }
  return 0;
}
