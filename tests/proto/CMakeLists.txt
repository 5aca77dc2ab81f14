es_add_test(proto_test SOURCES wire_test.cc LIBS es_proto)
