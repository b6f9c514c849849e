# Generated protobuf code for the wire protocol. Only src/common/wire links this target.
protobuf_generate_cpp(DSLAM_PROTO_SRCS DSLAM_PROTO_HDRS dslam.proto)
add_library(dslam_proto STATIC ${DSLAM_PROTO_SRCS} ${DSLAM_PROTO_HDRS})
# Generated headers are included as "dslam.pb.h".
target_include_directories(dslam_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(dslam_proto PUBLIC protobuf::libprotobuf)
set_target_properties(dslam_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
