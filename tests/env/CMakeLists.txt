es_add_test(env_test
  SOURCES
    hopper_model_test.cc
    hopper_test.cc
    walker2d_test.cc
    half_cheetah_test.cc
    ant_test.cc
    humanoid_test.cc
    all_tasks_test.cc
    env_api_test.cc
    no_alloc_test.cc
    physics_reset_test.cc
  LIBS es_env
)
