# The benchmark tools (standard-library Python, no build of their own).
add_test(NAME bench.paper_table COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_table_test.py)
# The grid driver on real es-train runs of a few seconds each.
add_test(NAME bench.paper_grid COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_grid_test.py
         ${PROJECT_BINARY_DIR}/learner/es-train)
set_tests_properties(bench.paper_grid PROPERTIES ENVIRONMENT "ES_MODEL_DIR=${ES_MODEL_DIR}" TIMEOUT 600)
