add_library(es_actor STATIC actor_loop.cc)
target_link_libraries(es_actor PUBLIC es_policy es_env)
