es_add_test(actor_test SOURCES actor_loop_test.cc patient_wait_test.cc LIBS es_actor_net)
