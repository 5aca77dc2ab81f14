#include "common/nn/gemm.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <stdexcept>

#include <Eigen/Dense>

#include "common/nn/packet_ops.h"
#include "common/nn/thread_pool.h"

// run_eigen calls Eigen internals whose signatures are those of the 3.4 series.
static_assert(EIGEN_VERSION_AT_LEAST(3, 4, 0), "es_nn needs Eigen 3.4");
static_assert(!EIGEN_VERSION_AT_LEAST(3, 4, 90), "Gemm uses Eigen 3.4 internals; check them before upgrading");

namespace es::nn {
namespace {

using Eigen::Index;
using detail::kPacketSize;
using detail::Packet;
using Kind = Epilogue::Kind;

// The register tile: kPanel packets of rows by kTileCols columns of accumulators, plus one packet of A per row
// packet, within the register file (AVX-512: 24 + 4 of 32; 16 registers: 12 + 2).
constexpr int kPanel = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS >= 32 ? 4 : 2;
constexpr int kTileCols = 6;
constexpr Index kPanelRows = kPanel * kPacketSize;
// The depth a tiled product takes in one pass; a longer one goes in blocks of it (blocked_in_depth).
constexpr Index kDepthBlock = 512;

template <typename P>
constexpr int kSize = Eigen::internal::unpacket_traits<P>::size;
// Whether a partial packet of P loads its rows alone, with the rest zero, in one instruction (AVX, AVX-512).
template <typename P>
constexpr bool kMaskedLoads = Eigen::internal::unpacket_traits<P>::masked_load_available;

// Calls f.template operator()<kind>(): the kernels take the epilogue's kind as a template argument.
template <typename F>
EIGEN_ALWAYS_INLINE void with_kind(Kind kind, F&& f) {
  switch (kind) {
    case Kind::kAccumulate:
      f.template operator()<Kind::kAccumulate>();
      break;
    case Kind::kAssign:
      f.template operator()<Kind::kAssign>();
      break;
    case Kind::kBiasActivation:
      f.template operator()<Kind::kBiasActivation>();
      break;
    case Kind::kActivationGrad:
      f.template operator()<Kind::kActivationGrad>();
      break;
  }
}

// The element-wise tail for one packet of rows of C, with activation f; aux points at the packet's bias, post or old C
// entries.
template <Kind kKind, typename P>
EIGEN_ALWAYS_INLINE P finish(Activation f, const P& acc, const float* aux) {
  using namespace Eigen::internal;
  if constexpr (kKind == Kind::kAccumulate) return padd(ploadu<P>(aux), acc);
  if constexpr (kKind == Kind::kAssign) return acc;
  if constexpr (kKind == Kind::kBiasActivation) {
    // ReLU, the hidden layers' activation, in line: a call, as the others take, costs more than its one max.
    const P pre = padd(acc, ploadu<P>(aux));
    return f == Activation::kRelu ? pmax(pre, pzero(pre)) : detail::activate(f, pre);
  }
  if constexpr (kKind == Kind::kActivationGrad) return detail::activation_grad(f, ploadu<P>(aux), acc);
}

// Where finish reads for rows [i, i + packet) of column j of C (c_ij is that packet's address in C).
template <Kind kKind>
EIGEN_ALWAYS_INLINE const float* aux_at(const Epilogue& ep, float* c_ij, Index i, Index j) {
  if constexpr (kKind == Kind::kAccumulate) return c_ij;
  if constexpr (kKind == Kind::kBiasActivation) return ep.aux + i;
  if constexpr (kKind == Kind::kActivationGrad) return ep.aux + i + j * ep.aux_stride;
  return nullptr;
}

// Stores the first `valid` rows of one packet of C through the epilogue. A partial packet goes through a buffer,
// so that its elements get exactly the instructions a full packet's do.
template <Kind kKind, typename P>
EIGEN_ALWAYS_INLINE void store(const Epilogue& ep, const P& acc, float* c_ij, Index i, Index j, Index valid) {
  const float* aux = aux_at<kKind>(ep, c_ij, i, j);
  if (valid >= kSize<P>) {
    Eigen::internal::pstoreu(c_ij, finish<kKind>(ep.activation, acc, aux));
    return;
  }
  alignas(EIGEN_MAX_ALIGN_BYTES) float in[kSize<P>] = {}, out[kSize<P>];
  if (aux != nullptr) std::copy(aux, aux + valid, in);
  Eigen::internal::pstore(out, finish<kKind>(ep.activation, acc, in));
  std::copy_n(out, std::min<Index>(valid, kSize<P>), c_ij);  // the min: GCC 12 cannot see valid < the packet size
}

// The first `valid` rows of one packet of C, the rest zero: a chain's sum so far, as store() left it.
EIGEN_ALWAYS_INLINE Packet load(const float* c_ij, Index valid) {
  if (valid >= kPacketSize) return Eigen::internal::ploadu<Packet>(c_ij);
  // Element by element over the whole packet: GCC 12 warns that a copy of `valid` floats may run past `in`.
  alignas(EIGEN_MAX_ALIGN_BYTES) float in[kPacketSize];
  for (int r = 0; r < kPacketSize; ++r) in[r] = r < valid ? c_ij[r] : 0.0f;
  return Eigen::internal::pload<Packet>(in);
}

// Stores a whole tile (every row and column of it in C) through the epilogue in straight-line code, the accumulators
// in registers, with the activation kAct known here: the loop in tile() spilled them and branched on each packet,
// which cost a first layer's product (depth 11–23) a sixth to a quarter of its time.
template <int kMv, Kind kKind, int kCols, Activation kAct>
EIGEN_ALWAYS_INLINE void store_whole(const Epilogue& ep, const Packet (&acc)[kCols][kMv], float* c, Index ldc, Index i0,
                                     Index j0) {
  using namespace Eigen::internal;
#pragma GCC unroll 8
  for (int t = 0; t < kCols; ++t) {
#pragma GCC unroll 4
    for (int v = 0; v < kMv; ++v) {
      float* c_tv = c + v * kPacketSize + t * ldc;
      pstoreu(c_tv, finish<kKind>(kAct, acc[t][v], aux_at<kKind>(ep, c_tv, i0 + v * kPacketSize, j0 + t)));
    }
  }
}

// Where registers are left over (a tile of fewer than kTileCols columns), GCC folds the loads of A into the
// multiply-adds, loading each packet once per column: a 4-column product took 4.1 µs instead of 3.0. An empty asm
// that takes the packets as register operands keeps each one loaded once.
template <int kMv>
EIGEN_ALWAYS_INLINE void keep_in_registers(Packet (&av)[kMv]) {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  if constexpr (kMv == 1) __asm__("" : "+v"(av[0]));
  if constexpr (kMv == 2) __asm__("" : "+v"(av[0]), "+v"(av[1]));
  if constexpr (kMv == 3) __asm__("" : "+v"(av[0]), "+v"(av[1]), "+v"(av[2]));
  if constexpr (kMv == 4) __asm__("" : "+v"(av[0]), "+v"(av[1]), "+v"(av[2]), "+v"(av[3]));
#endif
}

// C(i0 + [0, rows), j0 + [0, cols)) ← epilogue(Σ_p A(·, p) B(p, ·)), with A(i0 + r, p) at a[r + p * a_step] and
// B(p, j0 + t) at b[p * b_step + t * b_col]. rows ≤ kMv packets, cols ≤ kCols; missing columns repeat the last
// one, so that every load stays inside B. Each element is one multiply-add chain over p = 0, 1, …, k − 1.
//
// In an update the operands were last touched a network or more ago and have left the caches (measured: a 256-wide
// layer's product takes a third longer with its operands in memory), and the hardware prefetcher does not look far
// enough ahead for them. So the tile asks for its C's lines (and the post-activation's) before its multiply-adds,
// and, unless a_next is null, for kMv packets of rows at a_next, laid out as A (the next row panel's A, read in
// place), a tile ahead of their use, into L2.
template <int kMv, Kind kKind, int kCols, bool kResume>
EIGEN_ALWAYS_INLINE void tile(const Epilogue& ep, Index k, const float* a, Index a_step, const float* a_next,
                              const float* b, Index b_step, Index b_col, float* c, Index ldc, Index i0, Index j0,
                              Index rows, Index cols) {
  using namespace Eigen::internal;
  Index offset[kCols];
  for (int t = 0; t < kCols; ++t) offset[t] = std::min<Index>(t, cols - 1) * b_col;
  for (int t = 0; t < std::min<Index>(kCols, cols); ++t) {
    for (int v = 0; v < kMv; ++v) {
      __builtin_prefetch(c + v * kPacketSize + t * ldc, /*rw=*/1);
      if constexpr (kKind == Kind::kActivationGrad) {
        __builtin_prefetch(ep.aux + i0 + v * kPacketSize + (j0 + t) * ep.aux_stride);
      }
    }
  }
  Packet acc[kCols][kMv];
  for (int t = 0; t < kCols; ++t)
    for (int v = 0; v < kMv; ++v) acc[t][v] = pset1<Packet>(0.0f);
  if constexpr (kResume) {
    for (int t = 0; t < std::min<Index>(kCols, cols); ++t)
      for (int v = 0; v < kMv; ++v) acc[t][v] = load(c + v * kPacketSize + t * ldc, rows - v * kPacketSize);
  }
  for (Index p = 0; p < k; ++p, a += a_step, b += b_step) {
    if (a_next != nullptr) {
      for (int v = 0; v < kMv; ++v) __builtin_prefetch(a_next + v * kPacketSize, /*rw=*/0, /*locality=*/2);
      a_next += a_step;
    }
    Packet av[kMv];
    for (int v = 0; v < kMv; ++v) av[v] = ploadu<Packet>(a + v * kPacketSize);
    keep_in_registers(av);
    for (int t = 0; t < kCols; ++t) {
      const Packet bt = pset1<Packet>(b[offset[t]]);
      for (int v = 0; v < kMv; ++v) acc[t][v] = pmadd(av[v], bt, acc[t][v]);
    }
  }
  if (cols == kCols && rows == kMv * kPacketSize) {
    // No activation, or ReLU (the hidden layers'), in line; the others (tanh, ELU) through the loop below.
    const bool none = kKind == Kind::kAssign || kKind == Kind::kAccumulate || ep.activation == Activation::kIdentity;
    if (none) {
      store_whole<kMv, kKind, kCols, Activation::kIdentity>(ep, acc, c, ldc, i0, j0);
      return;
    }
    if (ep.activation == Activation::kRelu) {
      store_whole<kMv, kKind, kCols, Activation::kRelu>(ep, acc, c, ldc, i0, j0);
      return;
    }
  }
  for (int t = 0; t < kCols; ++t) {
    if (t >= cols) break;
    for (int v = 0; v < kMv; ++v) {
      store<kKind>(ep, acc[t][v], c + v * kPacketSize + t * ldc, i0 + v * kPacketSize, j0 + t, rows - v * kPacketSize);
    }
  }
}

// dst[p * width + r] = A(i + r, p) for r < rows, 0 up to width: one row panel, packed so that its packets load
// contiguously and never past the matrix. A(i, p) is at a[i * row_stride + p * col_stride].
void pack_panel(const float* a, Index row_stride, Index col_stride, Index i, Index rows, Index k, Index width,
                float* dst) {
  Index p0 = 0;
  if (col_stride == 1) {
    // A transposed operand: whole packet × packet blocks go through registers, transposed.
    using Block = Eigen::internal::PacketBlock<Packet, kPacketSize>;
    const Index full_rows = rows / kPacketSize * kPacketSize;
    // Each of the panel's rows is a stream of its own, more than the hardware prefetcher follows: each row's line
    // two blocks on is asked for here.
    constexpr Index kAhead = 2 * kPacketSize;
    for (; p0 + kPacketSize <= k; p0 += kPacketSize) {
      for (Index r = 0; r < full_rows; r += kPacketSize) {
        Block block;
        for (int q = 0; q < kPacketSize; ++q) {
          const float* row = a + (i + r + q) * row_stride + p0;
          if (p0 + kAhead < k) __builtin_prefetch(row + kAhead);
          block.packet[q] = Eigen::internal::ploadu<Packet>(row);
        }
        Eigen::internal::ptranspose(block);
        for (int q = 0; q < kPacketSize; ++q) Eigen::internal::pstoreu(dst + (p0 + q) * width + r, block.packet[q]);
      }
      for (Index p = p0; p < p0 + kPacketSize; ++p) {
        for (Index r = full_rows; r < rows; ++r) dst[p * width + r] = a[(i + r) * row_stride + p];
      }
    }
  }
  for (Index p = p0; p < k; ++p) {
    for (Index r = 0; r < rows; ++r) dst[p * width + r] = a[(i + r) * row_stride + p * col_stride];
  }
  for (Index p = 0; p < k; ++p) std::fill(dst + p * width + rows, dst + (p + 1) * width, 0.0f);
}

struct Operands {
  const float* a;
  Index a_row, a_col;  // A(i, p) at a[i * a_row + p * a_col]
  const float* b;
  Index b_step, b_col;  // B(p, j) at b[p * b_step + j * b_col]
};

// A row panel of A as a tile reads it: A(i + r, p) at data[r + p * step]; and the next panel's A, to be fetched
// meanwhile, laid out alike (or null).
struct PanelA {
  const float* data;
  Index step;
  const float* next;
};

template <int kMv, Kind kKind, bool kResume>
void panel_tile(const Epilogue& ep, Index k, const PanelA& pa, const Operands& o, float* c, Index ldc, Index i, Index j,
                Index rows, Index cols) {
  const float *a = pa.data, *a_next = pa.next;
  const Index a_step = pa.step;
  const float* b = o.b + j * o.b_col;
  float* c_ij = c + i + j * ldc;
  // A block's last columns, and products of 3 or 4 columns (an actor acting for 4 envs), on a tile just wide enough,
  // rather than the full one computing repeats of their last column.
  if (cols > kTileCols - 2) {
    tile<kMv, kKind, kTileCols, kResume>(ep, k, a, a_step, a_next, b, o.b_step, o.b_col, c_ij, ldc, i, j, rows, cols);
  } else if (cols > 2) {
    tile<kMv, kKind, kTileCols - 2, kResume>(ep, k, a, a_step, a_next, b, o.b_step, o.b_col, c_ij, ldc, i, j, rows,
                                             cols);
  } else {
    tile<kMv, kKind, 2, kResume>(ep, k, a, a_step, a_next, b, o.b_step, o.b_col, c_ij, ldc, i, j, rows, cols);
  }
}

// The block rows × cols of C. Row panels are packed where A's rows are not contiguous (a transposed A) or would
// be read past their end (a partial last packet); otherwise A is read in place.
template <Kind kKind, bool kResume = false>
void blocked(const Epilogue& ep, const Operands& o, Range rows, Range cols, Index k, float* c, Index ldc,
             float* workspace) {
  const bool pack_all = o.a_row != 1;
  const bool pack_last = rows.end % kPacketSize != 0;
  for (Index j = cols.begin; j < cols.end; j += kTileCols) {
    const Index tile_cols = std::min<Index>(kTileCols, cols.end - j);
    for (Index i = rows.begin; i < rows.end; i += kPanelRows) {
      const Index panel_rows = std::min(kPanelRows, rows.end - i);
      const int mv = static_cast<int>((panel_rows + kPacketSize - 1) / kPacketSize);
      // The first column tile reads A from memory: the next panel's, where it is whole and read in place, as this
      // one is, is fetched meanwhile.
      const Index next = i + kPanelRows;
      const bool fetch_next = j == cols.begin && !pack_all && next + kPanelRows <= rows.end;
      PanelA pa{.data = o.a + i, .step = o.a_col, .next = fetch_next ? o.a + next : nullptr};
      if (pack_all || (pack_last && i + panel_rows == rows.end)) {
        // Packed on the first column tile; a panel starts after the full ones before it.
        float* panel = pack_all ? workspace + (i - rows.begin) * k : workspace;
        pa.step = mv * kPacketSize;
        if (j == cols.begin) pack_panel(o.a, o.a_row, o.a_col, i, panel_rows, k, pa.step, panel);
        pa.data = panel;
      }
      switch (mv) {
        case 1:
          panel_tile<1, kKind, kResume>(ep, k, pa, o, c, ldc, i, j, panel_rows, tile_cols);
          break;
        case 2:
          panel_tile<2, kKind, kResume>(ep, k, pa, o, c, ldc, i, j, panel_rows, tile_cols);
          break;
        case 3:
          if constexpr (kPanel >= 3) panel_tile<3, kKind, kResume>(ep, k, pa, o, c, ldc, i, j, panel_rows, tile_cols);
          break;
        case 4:
          if constexpr (kPanel >= 4) panel_tile<4, kKind, kResume>(ep, k, pa, o, c, ldc, i, j, panel_rows, tile_cols);
          break;
      }
    }
  }
}

// blocked() at any depth. A long one (a weight gradient over CQL's 7680 proposals) goes in blocks of kDepthBlock,
// so that A's block stays in L2 for every column tile. Each chain runs on from the block before: its sum so far is
// stored to C and loaded back, exactly, so the bits are those of one pass. Accumulating into C needs C's old entries
// to the end, so it takes one pass.
template <Kind kKind>
void blocked_in_depth(const Epilogue& ep, const Operands& o, Range rows, Range cols, Index k, float* c, Index ldc,
                      float* workspace) {
  const Index depth = kKind == Kind::kAccumulate ? k : kDepthBlock;
  Index p0 = 0;
  do {
    const Index kb = std::min(depth, k - p0);
    const Operands at{.a = o.a + p0 * o.a_col,
                      .a_row = o.a_row,
                      .a_col = o.a_col,
                      .b = o.b + p0 * o.b_step,
                      .b_step = o.b_step,
                      .b_col = o.b_col};
    const bool last = p0 + kb == k;
    if (p0 == 0 && last) blocked<kKind>(ep, at, rows, cols, kb, c, ldc, workspace);
    else if (p0 == 0) blocked<Kind::kAssign>(Epilogue::assign(), at, rows, cols, kb, c, ldc, workspace);
    else if (!last) blocked<Kind::kAssign, true>(Epilogue::assign(), at, rows, cols, kb, c, ldc, workspace);
    else blocked<kKind, true>(ep, at, rows, cols, kb, c, ldc, workspace);
    p0 += kb;
  } while (p0 < k);
}

// The register panel of the vector product: as many row packets as leave room for a load and a broadcast.
constexpr int kVectorPanel = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS >= 32 ? 16 : 8;

// c[i] ← epilogue(Σ_p A(i, p) b[p]) for rows [i0, i0 + kMv packets of P), A column-major with leading dimension
// lda: tile's multiply-add chains with one column, so a batch of one gets the bits of any column of a larger batch
// (each lane is its own chain, whatever the packet's width). kPartial: the last packet holds fewer than a packet
// of rows (valid in all), its missing rows read as zeros: by a masked load, or through a zero-padded buffer.
template <typename P, int kMv, Kind kKind, bool kPartial>
EIGEN_ALWAYS_INLINE void vector_panel(const Epilogue& ep, const float* a, Index lda, const float* b, Index k, float* c,
                                      Index i0, Index valid) {
  using namespace Eigen::internal;
  constexpr int kWidth = kSize<P>;
  P acc[kMv];
  for (int v = 0; v < kMv; ++v) acc[v] = pset1<P>(0.0f);
  const float* col = a + i0;
  const Index tail = valid - (kMv - 1) * kWidth;  // rows in the last packet
  alignas(EIGEN_MAX_ALIGN_BYTES) float last[kWidth] = {};
  for (Index p = 0; p < k; ++p, col += lda) {
    const P bp = pset1<P>(b[p]);
    for (int v = 0; v < kMv - kPartial; ++v) acc[v] = pmadd(ploadu<P>(col + v * kWidth), bp, acc[v]);
    if constexpr (kPartial) {
      const float* l = col + (kMv - 1) * kWidth;
      if constexpr (kMaskedLoads<P>) {
        const auto rows = static_cast<typename unpacket_traits<P>::mask_t>((1u << tail) - 1);
        acc[kMv - 1] = pmadd(ploadu<P>(l, rows), bp, acc[kMv - 1]);
      } else {
        std::copy(l, l + tail, last);
        acc[kMv - 1] = pmadd(pload<P>(last), bp, acc[kMv - 1]);
      }
    }
  }
  for (int v = 0; v < kMv; ++v) {
    const Index i = i0 + v * kWidth;
    store<kKind>(ep, acc[v], c + i, i, 0, valid - v * kWidth);
  }
}

// The whole column, in panels of kVectorPanel packets and then halving ones; a partial last packet on its own.
template <typename P, Kind kKind>
void vector_product(const Epilogue& ep, const float* a, Index lda, const float* b, Index m, Index k, float* c) {
  constexpr int kWidth = kSize<P>;
  const Index full = m / kWidth * kWidth;
  for (Index i = 0; i < full;) {
    auto run = [&]<int kMv>(std::integral_constant<int, kMv>) {
      vector_panel<P, kMv, kKind, false>(ep, a, lda, b, k, c, i, kMv * kWidth);
      i += kMv * kWidth;
    };
    const Index packets = (full - i) / kWidth;
    if (packets >= kVectorPanel) run(std::integral_constant<int, kVectorPanel>{});
    else if (packets >= 8) run(std::integral_constant<int, 8>{});
    else if (packets >= 4) run(std::integral_constant<int, 4>{});
    else if (packets >= 2) run(std::integral_constant<int, 2>{});
    else run(std::integral_constant<int, 1>{});
  }
  if (full < m) vector_panel<P, 1, kKind, true>(ep, a, lda, b, k, c, full, m - full);
}

// Each column of C by vector_product on packets of P.
template <typename P>
void run_columns(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                 const Epilogue& ep) {
  const Index m = c.rows(), k = a.cols();
  for (Index j = 0; j < c.cols(); ++j) {
    Epilogue column = ep;  // a post-activation operand has a column per column of C
    if (ep.kind == Kind::kActivationGrad) column.aux = ep.aux + j * ep.aux_stride;
    const float* ad = a.data();
    const float* bd = b.data() + j * b.outerStride();
    float* cd = c.data() + j * c.outerStride();
    with_kind(ep.kind, [&]<Kind kKind>() { vector_product<P, kKind>(column, ad, a.outerStride(), bd, m, k, cd); });
  }
}

// Products of at most kDotMaxRows rows (an output layer) as dot products of the rows of op(A) with the columns of
// B, both contiguous, kRows × kDotCols packet-wide chains over p at a time: with so few rows, the tiles' packets
// would be mostly empty lanes. Element (i, j) is the reduction across the packet of its chain over the first
// k − k mod packet terms, then the last ones added one by one: the same arithmetic in any batch and any share of
// the columns. Row i of op(A) is at a + i * a_row; dots[t][i] receives element (i, j0 + t) of C.
constexpr int kDotRows = 4;
constexpr int kDotCols = 4;
constexpr Index kDotMaxRows = 8;
constexpr Index kDotColumn = (kDotMaxRows + kPacketSize - 1) / kPacketSize * kPacketSize;  // whole packets

template <int kRows>
EIGEN_ALWAYS_INLINE void dot_block(const float* a, Index a_row, const float* const* col, Index k, Index nc,
                                   float (*dots)[kDotColumn], Index i0) {
  using namespace Eigen::internal;
  const Index body = k / kPacketSize * kPacketSize;
  const float* row[kRows];
  for (int r = 0; r < kRows; ++r) row[r] = a + (i0 + r) * a_row;
  Packet acc[kRows][kDotCols];
  for (auto& rows : acc)
    for (Packet& x : rows) x = pset1<Packet>(0.0f);
  for (Index p = 0; p < body; p += kPacketSize) {
    Packet bv[kDotCols];
    for (int t = 0; t < kDotCols; ++t) bv[t] = ploadu<Packet>(col[t] + p);
    for (int r = 0; r < kRows; ++r) {
      const Packet av = ploadu<Packet>(row[r] + p);
      for (int t = 0; t < kDotCols; ++t) acc[r][t] = pmadd(av, bv[t], acc[r][t]);
    }
  }
  for (int r = 0; r < kRows; ++r)
    for (Index t = 0; t < nc; ++t) {
      float dot = predux(acc[r][t]);
      for (Index p = body; p < k; ++p) dot = std::fma(row[r][p], col[t][p], dot);
      dots[t][i0 + r] = dot;
    }
}

template <Kind kKind>
void dot_columns(const Epilogue& ep, const float* a, Index a_row, const float* b, Index ldb, Index m, Index k, float* c,
                 Index ldc, Range cols) {
  for (Index j0 = cols.begin; j0 < cols.end; j0 += kDotCols) {
    const Index nc = std::min<Index>(kDotCols, cols.end - j0);
    // A block's missing columns repeat its last one, so that every load stays inside B.
    const float* col[kDotCols];
    for (int t = 0; t < kDotCols; ++t) col[t] = b + (j0 + std::min<Index>(t, nc - 1)) * ldb;
    alignas(EIGEN_MAX_ALIGN_BYTES) float dots[kDotCols][kDotColumn] = {};
    Index i0 = 0;
    for (; i0 + kDotRows <= m; i0 += kDotRows) dot_block<kDotRows>(a, a_row, col, k, nc, dots, i0);
    switch (m - i0) {
      case 3:
        dot_block<3>(a, a_row, col, k, nc, dots, i0);
        break;
      case 2:
        dot_block<2>(a, a_row, col, k, nc, dots, i0);
        break;
      case 1:
        dot_block<1>(a, a_row, col, k, nc, dots, i0);
        break;
      default:
        break;
    }
    for (Index t = 0; t < nc; ++t)
      for (Index i = 0; i < m; i += kPacketSize)
        store<kKind>(ep, Eigen::internal::pload<Packet>(dots[t] + i), c + i + (j0 + t) * ldc, i, j0 + t, m - i);
  }
}

// to[i * k + p] = A(i, p) for the rows of a column-major A of at most kDotMaxRows rows: blocks of a narrow packet's
// width in columns and rows go through registers, transposed, read by masked loads, which never touch the rows
// past the last (no store writes them either): 1.6x faster than element by element at one column. A template, so
// that where P has no masked loads (SSE, NEON) their branch is discarded, not compiled.
template <typename P>
void pack_rows(const float* a, Index lda, Index m, Index k, float* to) {
  using namespace Eigen::internal;
  constexpr int kWidth = kSize<P>;
  Index p0 = 0;
  if constexpr (kMaskedLoads<P>) {
    for (; p0 + kWidth <= k; p0 += kWidth) {
      for (Index i0 = 0; i0 < m; i0 += kWidth) {
        const Index rows = std::min<Index>(kWidth, m - i0);
        const auto mask = static_cast<typename unpacket_traits<P>::mask_t>((1u << rows) - 1);
        PacketBlock<P, kWidth> block;
        for (int q = 0; q < kWidth; ++q) block.packet[q] = ploadu<P>(a + i0 + (p0 + q) * lda, mask);
        ptranspose(block);
        for (Index r = 0; r < rows; ++r) pstoreu(to + (i0 + r) * k + p0, block.packet[r]);
      }
    }
  }
  for (Index p = p0; p < k; ++p) {
    for (Index i = 0; i < m; ++i) to[i * k + p] = a[i + p * lda];
  }
}

// Lends caller-owned packing buffers and precomputed blocking sizes to Eigen's kernel.
class BorrowedBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  BorrowedBlocking(Index mc, Index nc, Index kc, float* block_a, float* block_b) {
    m_mc = mc;
    m_nc = nc;
    m_kc = kc;
    m_blockA = block_a;
    m_blockB = block_b;
  }
};

template <int LhsOrder, int RhsOrder>
void packed_product(Index m, Index n, Index k, const float* a, Index lda, const float* b, Index ldb, float* c,
                    Index ldc, BorrowedBlocking& blocking) {
  Eigen::internal::general_matrix_matrix_product<Index, float, LhsOrder, false, float, RhsOrder, false,
                                                 Eigen::ColMajor, 1>::run(m, n, k, a, lda, b, ldb, c, 1, ldc, 1.0f,
                                                                          blocking, nullptr);
}

ActingPackets cpu_acting_packets() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  __builtin_cpu_init();  // this runs before main, maybe before the runtime's own initializer
  if (kPacketSize > 8 && __builtin_cpu_is("intel")) return ActingPackets::kNarrow;
#endif
  return ActingPackets::kFull;
}

std::atomic<ActingPackets> g_acting_packets{cpu_acting_packets()};

}  // namespace

ActingPackets acting_packets() { return g_acting_packets.load(std::memory_order_relaxed); }

void set_acting_packets(ActingPackets packets) { g_acting_packets.store(packets, std::memory_order_relaxed); }

Gemm::Gemm(Op op, Index m, Index n, Index k) : op_(op), m_(m), n_(n), k_(k) {
  if (m < 0 || n < 0 || k < 0) throw std::invalid_argument("Gemm: negative dimension");
  // Two to eight rows (an actor's output layer) take the dot products wherever op(A)'s rows read contiguously,
  // whatever the number of columns; a weight gradient's (A·Bᵀ: B's rows are strided) take the tiles, or their
  // transpose (below). One row (a critic's output layer) is Eigen's matrix-vector product: 1.4x faster than the dot
  // products there.
  dot_ = m >= 2 && m <= kDotMaxRows && n >= 1 && op != Op::kNT;
  // Few rows of a weight gradient, not whole packets or a single one, waste the tiles' lanes; the transpose's rows
  // fill them: 3 × 256 over a batch of 256 takes 2.9 µs instead of 15.2, 17 × 256 10.8 instead of 22.8. Whole packets
  // from two on (32 or 48 rows) run as fast either way. Only the plain epilogues take it (run).
  transposed_ = op == Op::kNT && m >= 2 && m < n && (m <= kPacketSize || (m < kPanelRows && m % kPacketSize != 0));
  // From three columns on, the tiles (4 or 2 wide at a block's edge) read A once for all of them; one or two
  // columns take the vector path below, or Eigen's matrix-vector one.
  blocked_ = (m > kDotMaxRows || (op == Op::kNT && m >= 2)) && n >= kTileCols / 2;
  // One or two columns (acting, for one env or two) column by column on a taller register panel, in the blocked
  // kernel's arithmetic; two take the tiles instead where the acting packets are full (run).
  vector_ = op == Op::kNN && n >= 1 && n < kTileCols / 2 && m > kDotMaxRows;
  // Otherwise the same dispatch as Eigen's: tiny products go coefficient-wise and vector-shaped ones to GEMV.
  packed_ = !dot_ && !blocked_ && !vector_ && m > 0 && n > 0 && k > 0 && m != 1 && n != 1 &&
            m + n + k >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
  if (!packed_) return;
  kc_ = k;
  mc_ = m;
  nc_ = n;
  Eigen::internal::computeProductBlockingSizes<float, float, 1>(kc_, mc_, nc_, Index{1});
  lhs_block_ = mc_ * kc_;
  rhs_block_ = kc_ * nc_;
}

Index Gemm::workspace_size() const {
  if (transposed_) return padded(n_ * m_) + kPanelRows * k_;  // B·Aᵀ, and a panel of B's rows packed
  if (dot_) return op_ == Op::kNN ? padded(m_ * k_) : 0;  // A's rows, packed contiguous
  // Two columns may take the tiles, by the acting packets of the moment.
  if (blocked_ || (vector_ && n_ == 2)) {
    return (op_ == Op::kTN ? (m_ + kPacketSize - 1) / kPacketSize * kPacketSize : kPanelRows) * k_;
  }
  return packed_ ? padded(lhs_block_) + rhs_block_ : 0;
}

void Gemm::run(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
               const Epilogue& ep, float* workspace, int part, int parts) const {
  const bool ta = op_ == Op::kTN;
  const bool tb = op_ == Op::kNT;
  if ((ta ? a.cols() : a.rows()) != m_ || (ta ? a.rows() : a.cols()) != k_ ||
      (tb ? b.cols() : b.rows()) != k_ || (tb ? b.rows() : b.cols()) != n_ || c.rows() != m_ || c.cols() != n_) {
    throw std::invalid_argument("Gemm::run: operand shapes differ from the planned product");
  }
  if (ep.kind == Kind::kActivationGrad && ep.aux == nullptr) throw std::invalid_argument("Gemm::run: no post");
  if (ep.kind == Kind::kBiasActivation && ep.aux == nullptr) throw std::invalid_argument("Gemm::run: no bias");
#if EIGEN_MAX_ALIGN_BYTES > 0
  // Eigen's kernel reads the packed blocks with aligned packet loads.
  if (workspace_size() > 0 && reinterpret_cast<std::uintptr_t>(workspace) % EIGEN_MAX_ALIGN_BYTES != 0) {
    throw std::invalid_argument("Gemm::run: workspace is not aligned to EIGEN_MAX_ALIGN_BYTES");
  }
#endif
  if (transposed_ && (ep.kind == Kind::kAssign || ep.kind == Kind::kAccumulate)) {
    // C's columns are the transpose's rows: shared by whole packets, as the tiles share rows.
    run_transposed(a, b, c, ep.kind == Kind::kAccumulate, workspace, split(n_, kPacketSize, part, parts));
    return;
  }
  const bool tiles = blocked_ || two_column_tiles();
  if (vector_ && !tiles) {
    if (part == 0) run_vector(a, b, c, ep);  // at depth 0 the chains are empty: the epilogue of zero
    return;
  }
  if (dot_) {
    run_dots(a, b, c, ep, workspace, split(n_, kDotCols, part, parts));
    return;
  }
  if (!tiles) {
    if (part == 0) run_eigen(a, b, c, ep, workspace);
    return;
  }
  // Parts share the columns of C where there are enough to go round, each part then writing one contiguous
  // stretch of C (interleaved rows would have the cores' prefetchers fight over each other's cache lines);
  // otherwise whole packets of rows, so that a packet's lanes are the same however the rows are shared.
  const bool by_columns = n_ >= kTileCols * 4 * parts;
  const Range rows = by_columns ? Range{0, m_} : split(m_, kPacketSize, part, parts);
  const Range cols = by_columns ? split(n_, kTileCols, part, parts) : Range{0, n_};
  if (rows.size() == 0 || cols.size() == 0) return;
  // A transposed column-major operand is the same memory read along the other index.
  const Operands o{.a = a.data(),
                   .a_row = ta ? a.outerStride() : 1,
                   .a_col = ta ? 1 : a.outerStride(),
                   .b = b.data(),
                   .b_step = tb ? b.outerStride() : 1,
                   .b_col = tb ? 1 : b.outerStride()};
  float* const cd = c.data();
  const Index ldc = c.outerStride();
  with_kind(ep.kind, [&]<Kind kKind>() { blocked_in_depth<kKind>(ep, o, rows, cols, k_, cd, ldc, workspace); });
}

// Two columns on full packets take the tiles, which read A once for both: 2.4 µs instead of 3.1 for a 256-256 layer.
// On narrow packets each column's pass is still the faster.
bool Gemm::two_column_tiles() const {
  return vector_ && n_ == 2 && acting_packets() == ActingPackets::kFull;
}

void Gemm::run_transposed(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                          bool accumulate, float* workspace, Range cols) const {
  if (cols.size() == 0) return;
  // (B·Aᵀ)(j, i) = Σ_p B(j, p) A(i, p): B's rows are read in place, A(i, p) is broadcast.
  const Operands o{
      .a = b.data(), .a_row = 1, .a_col = b.outerStride(), .b = a.data(), .b_step = a.outerStride(), .b_col = 1};
  float* const bat = workspace;  // n × m, column-major
  blocked_in_depth<Kind::kAssign>(Epilogue::assign(), o, cols, Range{0, m_}, k_, bat, n_, workspace + padded(n_ * m_));
  // The tiles' kAccumulate adds the old entry to the chain's sum, as this does.
  for (Index j = cols.begin; j < cols.end; ++j) {
    for (Index i = 0; i < m_; ++i) c(i, j) = accumulate ? c(i, j) + bat[j + i * n_] : bat[j + i * n_];
  }
}

void Gemm::run_vector(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                      const Epilogue& ep) const {
  // The full packet, too, where the epilogue's activation would round differently on the narrow one.
  if (acting_packets() == ActingPackets::kNarrow &&
      (ep.kind != Kind::kBiasActivation || detail::same_bits_at_any_width(ep.activation))) {
    run_columns<detail::NarrowPacket>(a, b, c, ep);
  } else {
    run_columns<Packet>(a, b, c, ep);
  }
}

void Gemm::run_dots(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                    const Epilogue& ep, float* workspace, Range cols) const {
  if (cols.size() == 0) return;
  // Aᵀ's rows are A's columns, in place; A's own rows are packed, k floats each.
  const float* rows = a.data();
  Index row_stride = a.outerStride();
  if (op_ == Op::kNN) {
    pack_rows<detail::NarrowPacket>(a.data(), a.outerStride(), m_, k_, workspace);
    rows = workspace;
    row_stride = k_;
  }
  with_kind(ep.kind, [&]<Kind kKind>() {
    dot_columns<kKind>(ep, rows, row_stride, b.data(), b.outerStride(), m_, k_, c.data(), c.outerStride(), cols);
  });
}

void Gemm::run_eigen(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b, Eigen::Ref<Matrix> c,
                     const Epilogue& ep, float* workspace) const {
  switch (ep.kind) {
    case Kind::kAccumulate: break;
    case Kind::kAssign:
    case Kind::kActivationGrad: c.setZero(); break;
    case Kind::kBiasActivation: c.colwise() = Eigen::Map<const Vector>(ep.aux, m_); break;
  }
  if (m_ > 0 && n_ > 0 && k_ > 0) {
    if (!packed_) {
      switch (op_) {
        case Op::kNN: c.noalias() += a * b; break;
        case Op::kNT: c.noalias() += a * b.transpose(); break;
        case Op::kTN: c.noalias() += a.transpose() * b; break;
      }
    } else {
      BorrowedBlocking blocking(mc_, nc_, kc_, workspace, workspace + padded(lhs_block_));
      // A transposed column-major operand is the same memory read as row-major with the same stride.
      switch (op_) {
        case Op::kNN:
          packed_product<Eigen::ColMajor, Eigen::ColMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                           b.outerStride(), c.data(), c.outerStride(), blocking);
          break;
        case Op::kNT:
          packed_product<Eigen::ColMajor, Eigen::RowMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                           b.outerStride(), c.data(), c.outerStride(), blocking);
          break;
        case Op::kTN:
          packed_product<Eigen::RowMajor, Eigen::ColMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                           b.outerStride(), c.data(), c.outerStride(), blocking);
          break;
      }
    }
  }
  if (ep.kind == Kind::kBiasActivation) apply_activation(ep.activation, c, c);
  if (ep.kind == Kind::kActivationGrad) {
    const Eigen::Map<const Matrix, 0, Eigen::OuterStride<>> post(ep.aux, m_, n_, Eigen::OuterStride<>(ep.aux_stride));
    activation_backward(ep.activation, post, c, c);
  }
}

}  // namespace es::nn
