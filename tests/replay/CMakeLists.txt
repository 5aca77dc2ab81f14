es_add_test(replay_test SOURCES ring_buffer_test.cc LIBS es_replay)
