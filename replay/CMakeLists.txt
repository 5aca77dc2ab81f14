add_library(es_replay STATIC
  ring_buffer.cc
  sampler.cc
  local_replay.cc
  rate_limiter.cc
)
target_link_libraries(es_replay PUBLIC es_common)

# The es-replay server and its snapshot format: the replay behind ZeroMQ, so it sees the wire schema.
add_library(es_replay_server STATIC
  actor_table.cc
  background_snapshot.cc
  journal.cc
  refusals.cc
  replay_server.cc
  snapshot.cc
  throttled_log.cc
)
target_link_libraries(es_replay_server PUBLIC es_replay es_proto)

add_executable(es-replay es_replay_main.cc)
target_link_libraries(es-replay PRIVATE es_replay_server es_learner es_env)
