add_library(es_learner STATIC
  agent_factory.cc
  behavior_cloning.cc
  behavior_vae.cc
  checkpoint.cc
  command_line.cc
  conservative_penalty.cc
  critic_ensemble.cc
  divergence.cc
  es_target.cc
  evaluator.cc
  offline_trainer.cc
  ood_regression.cc
  sac.cc
  tanh_gaussian.cc
  td3.cc
  train_config.cc
  train_metrics.cc
  trainer.cc
)
target_link_libraries(es_learner PUBLIC es_policy es_env es_dataset es_replay es_actor CLI11::CLI11)

add_executable(es-train es_train_main.cc)
target_link_libraries(es-train PRIVATE es_learner)

# The distributed learner: the same agent behind ZeroMQ seams (es-replay for samples, actors for weights).
add_library(es_learner_net STATIC
  async_evaluator.cc
  distributed_learner.cc
  fleet_metrics.cc
  replay_source.cc
  weight_publisher.cc
)
target_link_libraries(es_learner_net PUBLIC es_learner es_actor_net es_proto)

add_executable(es-learner es_learner_main.cc)
target_link_libraries(es-learner PRIVATE es_learner_net)
