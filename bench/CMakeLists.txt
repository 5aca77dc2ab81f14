# Performance benchmarks (bench/perf.sh runs them); never part of the test suite.
add_executable(learner_bench learner_bench.cc)
target_link_libraries(learner_bench PRIVATE es_learner)

add_executable(actor_bench actor_bench.cc)
target_link_libraries(actor_bench PRIVATE es_actor_net es_learner)

add_executable(replay_bench replay_bench.cc)
target_link_libraries(replay_bench PRIVATE es_learner_net)

add_executable(update_parity update_parity.cc)
target_link_libraries(update_parity PRIVATE es_learner)

add_executable(machine_bench machine_bench.cc)
target_link_libraries(machine_bench PRIVATE es_nn CLI11::CLI11 Threads::Threads)
