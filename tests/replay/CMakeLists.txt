es_add_test(replay_test SOURCES ring_buffer_test.cc rate_limiter_test.cc LIBS es_replay)
es_add_test(replay_server_test
  SOURCES actor_table_test.cc journal_test.cc snapshot_test.cc replay_server_test.cc
  LIBS es_replay_server es_actor_net
)
