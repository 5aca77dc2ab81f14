es_add_test(nn_test
  SOURCES
    activation_test.cc
    adam_test.cc
    flush_denormals_test.cc
    gemm_test.cc
    loss_test.cc
    mlp_test.cc
    no_alloc_test.cc
    serialize_test.cc
    thread_pool_test.cc
  # es_learner for the agents' updates in no_alloc_test.
  LIBS es_nn es_learner)
# As in common/nn: GCC 12 warns falsely inside its own AVX-512 headers when Eigen kernels are inlined (PR 105593).
target_compile_options(nn_test PRIVATE
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized>)
