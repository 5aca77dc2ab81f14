add_library(es_common STATIC
  binary_io.cc
  csv.cc
  env_digest.cc
  error_line.cc
  progress.cc
  rng.cc
  run_dir.cc
  transition.cc
)
target_include_directories(es_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(es_common PUBLIC Eigen3::Eigen spdlog::spdlog PRIVATE ZLIB::ZLIB)

add_subdirectory(nn)
add_subdirectory(env)
add_subdirectory(dataset)

# The acting half of an agent, shared by actors and the learner's evaluator.
add_library(es_policy STATIC policy.cc policy_file.cc)
target_link_libraries(es_policy PUBLIC es_nn)
