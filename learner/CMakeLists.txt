add_library(es_learner STATIC
  agent_factory.cc
  critic_ensemble.cc
  es_target.cc
  evaluator.cc
  td3.cc
  train_config.cc
  train_metrics.cc
  trainer.cc
)
target_link_libraries(es_learner PUBLIC es_policy es_env es_replay es_actor CLI11::CLI11)

add_executable(es-train es_train_main.cc)
target_link_libraries(es-train PRIVATE es_learner)
