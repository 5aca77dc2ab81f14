es_add_test(es_env_cli_test
  SOURCES es_env_cli_test.cc
  LIBS es_env
)
target_compile_definitions(es_env_cli_test PRIVATE ES_ENV_BINARY="$<TARGET_FILE:es-env>")
add_dependencies(es_env_cli_test es-env)
