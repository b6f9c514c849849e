dslam_test(calibrate_test LABEL unit SOURCES calibrate_test.cc
  DEPS dslam_calibrate dslam_render dslam_camera)
dslam_test(calibrate_tool_test LABEL unit SOURCES calibrate_tool_test.cc DEPS dslam_render dslam_camera)
add_dependencies(calibrate_tool_test dslam-calibrate dslam-render)
