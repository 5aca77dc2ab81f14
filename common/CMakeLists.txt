add_library(es_common STATIC
  rng.cc
  run_dir.cc
  csv.cc
)
target_include_directories(es_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(es_common PUBLIC Eigen3::Eigen spdlog::spdlog)

add_subdirectory(nn)
add_subdirectory(env)
