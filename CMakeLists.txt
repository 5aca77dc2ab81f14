cmake_minimum_required(VERSION 3.25)
project(es-rl VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the learner is GEMM-bound and debug builds are ~50x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ES_NATIVE "Compile with -march=native (AVX-512 GEMM where the CPU has it)" ON)
option(ES_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ES_BUILD_BENCH "Build the benchmarks in bench/" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
# GCC 12's AVX-512 intrinsics, reached through Eigen's kernels under -march=native, raise a false
# -Wmaybe-uninitialized on their `__m512 __Y = __Y;` placeholders (GCC PR 105593).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-maybe-uninitialized)
endif()
if(ES_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(mujoco REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(cppzmq REQUIRED)

# Where es-* binaries look for MJCF models unless --model-dir or ES_MODEL_DIR says otherwise.
set(ES_MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/common/env/models")

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(replay)
add_subdirectory(learner)
add_subdirectory(actor)
add_subdirectory(tools)

if(ES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ES_BUILD_BENCH)
  add_subdirectory(bench)
endif()
