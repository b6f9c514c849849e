dslam_test(security_handshake_test LABEL integration LABELS security
  SOURCES security_handshake_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
# The libFuzzer entry point over seeded random inputs, in a normal (gcc) build.
dslam_test(security_decoder_fuzz_test LABEL unit LABELS security
  SOURCES decoder_fuzz_test.cc ${PROJECT_SOURCE_DIR}/tests/fuzz/frame_decoder_fuzz.cc
  DEPS dslam_net dslam_wire dslam_wire_testing TIMEOUT 120)
