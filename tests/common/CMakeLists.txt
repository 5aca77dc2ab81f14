es_add_test(common_test SOURCES common_test.cc LIBS es_common)
