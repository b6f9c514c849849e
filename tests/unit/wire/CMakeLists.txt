# Sample messages shared by the wire/net tests and benchmarks.
add_library(dslam_wire_testing STATIC test_messages.cc)
target_include_directories(dslam_wire_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dslam_wire_testing PUBLIC dslam_wire opencv_imgproc)

dslam_test(wire_roundtrip_test LABEL unit SOURCES wire_roundtrip_test.cc
  DEPS dslam_wire dslam_wire_testing)
dslam_test(keyframe_codec_test LABEL unit SOURCES keyframe_codec_test.cc
  DEPS dslam_wire dslam_wire_testing)
dslam_test(wire_validation_test LABEL unit SOURCES wire_validation_test.cc
  DEPS dslam_wire dslam_wire_testing)
dslam_test(map_file_test LABEL unit SOURCES map_file_test.cc
  DEPS dslam_wire dslam_wire_testing)
dslam_test(map_journal_sync_test LABEL unit SOURCES map_journal_sync_test.cc
  DEPS dslam_wire dslam_wire_testing)
