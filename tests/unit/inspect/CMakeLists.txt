dslam_test(inspect_test LABEL unit SOURCES inspect_test.cc
  DEPS dslam_inspect dslam_render dslam_wire dslam_features)
add_dependencies(inspect_test dslam-inspect)
