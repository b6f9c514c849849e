dslam_test(security_handshake_test LABEL integration LABELS security
  SOURCES security_handshake_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
# The libFuzzer entry point over seeded random inputs, in a normal (gcc) build.
dslam_test(security_decoder_fuzz_test LABEL unit LABELS security
  SOURCES decoder_fuzz_test.cc ${PROJECT_SOURCE_DIR}/tests/fuzz/frame_decoder_fuzz.cc
    ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_seeds.cc
  DEPS dslam_net dslam_wire dslam_wire_testing TIMEOUT 120)
target_include_directories(security_decoder_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)
# Optional TLS (docs/faults.md, "TLS"). Certificates are made in the tests with the OpenSSL C
# API (no `openssl` binary needed).
find_package(OpenSSL REQUIRED)
add_library(dslam_tls_testing STATIC test_certificates.cc)
target_include_directories(dslam_tls_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dslam_tls_testing PUBLIC OpenSSL::Crypto glog::glog)
dslam_test(security_tls_test LABEL integration LABELS security
  SOURCES tls_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing dslam_tls_testing dslam_fault_proxy
  TIMEOUT 120)
dslam_test(security_tls_daemon_test LABEL integration LABELS security
  SOURCES tls_daemon_test.cc
  DEPS dslam_enode_collab dslam_net dslam_net_testing dslam_wire_testing dslam_tls_testing
  TIMEOUT 180)
add_dependencies(security_tls_daemon_test mnode enode)
# Every FromProto through the second libFuzzer entry point, in a normal build.
dslam_test(security_message_fuzz_test LABEL unit LABELS security
  SOURCES message_fuzz_test.cc ${PROJECT_SOURCE_DIR}/tests/fuzz/message_fuzz.cc
    ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_seeds.cc
  DEPS dslam_net dslam_wire dslam_wire_testing TIMEOUT 120)
target_include_directories(security_message_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)
