es_add_test(learner_test SOURCES es_target_test.cc LIBS es_learner)
