add_library(es_nn STATIC
  activation.cc
  adam.cc
  gemm.cc
  loss.cc
  mlp.cc
  serialize.cc
)
target_link_libraries(es_nn PUBLIC es_common Eigen3::Eigen)

# GCC 12's own AVX-512 intrinsics (reached through Eigen's kernels under -march=native) trip a false
# -Wmaybe-uninitialized on their `__m512 __Y = __Y;` placeholders (GCC PR 105593). Other targets that inline
# Eigen products need the same flag.
target_compile_options(es_nn PRIVATE
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized>)
