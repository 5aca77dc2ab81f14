# The distributed mode, labelled `integration` (ctest -L integration): its seams in one process over loopback,
# then real es-replay / es-learner / es-actor processes, each scenario script starting what it needs on loopback
# ports from 20000 up to the kernel's ephemeral range and killing it all on exit.
add_executable(integration_test seams_test.cc fleet_parts_test.cc)
target_link_libraries(integration_test PRIVATE es_learner_net es_replay_server GTest::gtest GTest::gtest_main)
gtest_discover_tests(integration_test TEST_PREFIX integration. DISCOVERY_TIMEOUT 60
                     PROPERTIES ENVIRONMENT "ES_MODEL_DIR=${ES_MODEL_DIR}" LABELS integration)

foreach(scenario fleet_trains launch_interrupted launch_port_taken launch_run_in_use actor_rejoins replay_restarts
         learner_restarts learner_checkpoint_evals mismatched_actor paused_peers
         launch_restarts launch_diverged launch_killed)
  add_test(NAME integration.${scenario}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${scenario}_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  # One scenario at a time: each runs four processes, and on a small machine two at once would starve each other.
  set_tests_properties(integration.${scenario} PROPERTIES ENVIRONMENT "ES_MODEL_DIR=${ES_MODEL_DIR}" TIMEOUT 180
                       LABELS integration RESOURCE_LOCK es_processes)
endforeach()
