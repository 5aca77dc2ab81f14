es_add_test(learner_test SOURCES es_target_test.cc sac_test.cc td3_test.cc threads_test.cc trainer_test.cc LIBS es_learner)
