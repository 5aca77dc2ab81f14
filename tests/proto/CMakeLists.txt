es_add_test(proto_test SOURCES wire_test.cc zmq_io_test.cc LIBS es_proto)
