es_add_test(learner_test SOURCES behavior_vae_test.cc command_line_test.cc conservative_penalty_test.cc offline_regularizers_test.cc critic_ensemble_test.cc divergence_test.cc es_target_test.cc ood_regression_test.cc sac_test.cc td3_test.cc threads_test.cc train_metrics_test.cc trainer_test.cc
             LIBS es_learner)
if(ES_BUILD_BENCH)
  add_test(NAME learner.updates_match_pytorch
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/update_parity_test.sh $<TARGET_FILE:update_parity>
                   ${PROJECT_SOURCE_DIR}/bench/update_parity.py)
  set_tests_properties(learner.updates_match_pytorch PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
