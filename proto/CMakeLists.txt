find_package(Protobuf REQUIRED)

add_library(es_proto STATIC es.proto wire.cc zmq_io.cc)
protobuf_generate(TARGET es_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(es_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(es_proto PUBLIC protobuf::libprotobuf cppzmq es_common)
