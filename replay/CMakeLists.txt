add_library(es_replay STATIC
  ring_buffer.cc
  sampler.cc
  local_replay.cc
)
target_link_libraries(es_replay PUBLIC es_common)
