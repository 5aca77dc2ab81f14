# es-env: roll a task out from reset and print the episode as CSV (see common/env/README.md).
add_executable(es-env es_env_main.cc)
target_link_libraries(es-env PRIVATE es_env CLI11::CLI11)
