# The benchmark reporting tools (standard-library Python, no build).
add_test(NAME bench.paper_table COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_table_test.py)
