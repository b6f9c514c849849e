dslam_test(inspect_test LABEL unit SOURCES inspect_test.cc
  DEPS dslam_inspect dslam_render dslam_wire dslam_features)
add_dependencies(inspect_test dslam-inspect)
dslam_test(standalone_dump_test LABEL unit SOURCES standalone_dump_test.cc DEPS dslam_wire dslam_camera)
add_dependencies(standalone_dump_test dslam-inspect)
