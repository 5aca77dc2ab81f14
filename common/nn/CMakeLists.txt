add_library(es_nn STATIC
  activation.cc
  adam.cc
  gemm.cc
  loss.cc
  mlp.cc
  serialize.cc
  thread_pool.cc
)
target_link_libraries(es_nn PUBLIC es_common Eigen3::Eigen Threads::Threads)

# GCC 12's own AVX-512 intrinsics (reached through Eigen's kernels under -march=native) trip a false
# -Wmaybe-uninitialized on their `__m512 __Y = __Y;` placeholders (GCC PR 105593), and a false -Wuninitialized where
# Eigen's packet math (expm1) is inlined here. Other targets that inline Eigen products need the same flags.
target_compile_options(es_nn PRIVATE
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized -Wno-uninitialized>)
# Eigen's PacketBlock<Packet16f, 16> drops the vector type's alignment attribute as a template argument, which GCC
# reports; the block lives in registers, so nothing depends on it.
target_compile_options(es_nn PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-ignored-attributes>)
