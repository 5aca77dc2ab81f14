#pragma once
// Matrix products for the MLP's hot loop, C (m × n) ← op(A) · op(B) with a fused element-wise tail, float32 and
// column-major, that never touch the heap once planned.
//
// Products of more than 8 rows run on our own register-tiled kernel, written with Eigen's packet primitives (AVX-512
// here; AVX, SSE or NEON where that is what the build targets). It computes every element of C as one chain of
// multiply-adds in k order, the same in every tile, and splits work between threads by columns, or by whole packets of
// rows: so the bits of a result never depend on how many threads shared it. A one-column product (an actor acting for
// one env) runs the same chains on a taller register panel, of packets at most 256 bits wide where 512-bit arithmetic
// would slow the physics after it (acting_packets below), so its bits are those of that column in any batch; a
// two-column one too on such packets, and on the tiles otherwise. An actor's output layer, of 2 to 8 rows, is dot
// products of A's rows with B's columns at any batch, split by columns: the same bits for one column as in a batch,
// too. A weight gradient of few rows (A·Bᵀ, fewer rows than columns, the rows not whole packets) is computed as its
// transpose B·Aᵀ on the tiles, whose packets are then full, and transposed into C: the same multiply-adds with their
// factors swapped, so the same bits. Smaller products (one row: a critic's output layer) go to
// Eigen's kernels, driven with caller-owned packing buffers (Eigen's own GEMM mallocs them on every call past
// EIGEN_STACK_ALLOCATION_LIMIT), on one thread.

#include <Eigen/Core>

#include "common/nn/activation.h"
#include "common/nn/thread_pool.h"
#include "common/nn/types.h"

namespace es::nn {

// What each element of the product becomes as it is stored: the element-wise tail of a layer, fused into the
// product so that C is written once.
struct Epilogue {
  enum class Kind {
    kAccumulate,      // C += AB
    kAssign,          // C = AB
    kBiasActivation,  // C = f(AB + bias): a layer's forward; bias has one entry per row of C
    kActivationGrad,  // C = AB ⊙ f'(z), given post = f(z) shaped like C: backward into the layer below
  };

  static Epilogue accumulate() { return {}; }
  static Epilogue assign() { return {.kind = Kind::kAssign}; }
  static Epilogue bias_activation(Activation f, const float* bias) {
    return {.kind = Kind::kBiasActivation, .activation = f, .aux = bias};
  }
  static Epilogue activation_grad(Activation f, const Eigen::Ref<const Matrix>& post) {
    return {.kind = Kind::kActivationGrad, .activation = f, .aux = post.data(), .aux_stride = post.outerStride()};
  }

  Kind kind = Kind::kAccumulate;
  Activation activation = Activation::kIdentity;
  const float* aux = nullptr;   // the bias, or post
  Eigen::Index aux_stride = 0;  // post's outer stride
};

// The packets a one- or two-column product runs on; both give the same bits. kNarrow (at most 256 bits) by default
// on Intel CPUs with 512-bit packets, whose cores slow the physics after 512-bit arithmetic; kFull elsewhere: on
// AMD's Zen cores, which run it at full clock, a 256-256 policy acts for one env in 2.1 µs instead of 3.9. (An output
// layer of 2 to 8 rows runs its dot products on full packets at either setting: their bits depend on the width.)
enum class ActingPackets { kFull, kNarrow };
ActingPackets acting_packets();
// For this process from now on (tests compare the two). Thread-safe.
void set_acting_packets(ActingPackets packets);

class Gemm {
 public:
  // Which operand, if either, enters the product transposed.
  enum class Op { kNN, kNT, kTN };

  Gemm() = default;
  // k is the depth: the columns of op(A), the rows of op(B).
  Gemm(Op op, Eigen::Index m, Eigen::Index n, Eigen::Index k);

  // Floats of scratch that one part of run() needs; the scratch must be aligned to EIGEN_MAX_ALIGN_BYTES, as the
  // data of any Vector is.
  Eigen::Index workspace_size() const;
  // Whether run() can share the rows between several parts; otherwise part 0 computes them all.
  bool splits() const { return blocked_ || dot_; }

  // c += op(a) · op(b) on the calling thread; the shapes must be those given to the constructor.
  void accumulate(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                  float* workspace) const {
    run(a, b, c, Epilogue::accumulate(), workspace);
  }
  // Part `part` of `parts` of the product with epilogue ep: the parts cover C once between them, so they may run
  // concurrently, each with its own workspace. Throws std::invalid_argument on a shape mismatch.
  void run(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
           const Epilogue& ep, float* workspace, int part = 0, int parts = 1) const;

 private:
  // Keeps the rhs packing buffer on the same alignment as the start of the workspace.
  static Eigen::Index padded(Eigen::Index floats) { return (floats + 15) / 16 * 16; }
  bool two_column_tiles() const;
  // C = or += (B·Aᵀ)ᵀ, for the columns `cols` of C; workspace holds B·Aᵀ and the tiles' packing.
  void run_transposed(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                      bool accumulate, float* workspace, Range cols) const;
  void run_vector(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                  const Epilogue& ep) const;
  // The columns `cols` of C by the dot products; workspace holds A's rows for an NN product.
  void run_dots(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                const Epilogue& ep, float* workspace, Range cols) const;
  void run_eigen(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                 const Epilogue& ep, float* workspace) const;

  Op op_ = Op::kNN;
  Eigen::Index m_ = 0, n_ = 0, k_ = 0;
  // Our kernel; otherwise Eigen's, packed (with the blocking below) or, where Eigen would take its matrix-vector
  // or coefficient-wise path, which allocates nothing anyway, not.
  bool blocked_ = false;
  bool vector_ = false;      // a one- or two-column NN product: our kernel's arithmetic on a taller register panel
  bool dot_ = false;         // fewer rows than a tile's packet panel, as dot products (run_dots)
  bool transposed_ = false;  // a weight gradient of few rows, as its transpose (run_transposed)
  bool packed_ = false;
  Eigen::Index mc_ = 0, nc_ = 0, kc_ = 0;
  Eigen::Index lhs_block_ = 0, rhs_block_ = 0;
};

}  // namespace es::nn
