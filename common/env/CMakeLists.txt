add_library(es_env STATIC
  env.cc
  mujoco_env.cc
  physics_reset.cc
  hopper.cc
  walker2d.cc
  half_cheetah.cc
  ant.cc
  humanoid_base.cc
  humanoid.cc
  humanoid_standup.cc
)
target_link_libraries(es_env PUBLIC es_common mujoco::mujoco)

# Default model directory baked into the library; EnvOptions::model_dir and $ES_MODEL_DIR override it.
if(NOT DEFINED ES_MODEL_DIR)
  set(ES_MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models")
endif()
target_compile_definitions(es_env PRIVATE ES_ENV_DEFAULT_MODEL_DIR="${ES_MODEL_DIR}")
