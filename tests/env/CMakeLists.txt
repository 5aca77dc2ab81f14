es_add_test(env_test
  SOURCES
    hopper_model_test.cc
    hopper_test.cc
    env_api_test.cc
    no_alloc_test.cc
  LIBS es_env
)
