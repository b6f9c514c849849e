dslam_test(enode_replay_test LABEL integration SOURCES enode_replay_test.cc
  DEPS dslam_enode_app dslam_experiment dslam_render dslam_io dslam_geometry opencv_imgcodecs TIMEOUT 600)
dslam_test(enode_tracking_gt_depth_test LABEL integration SOURCES tracking_gt_depth_test.cc
  DEPS dslam_enode_tracking dslam_enode_mapping dslam_io dslam_camera)
dslam_test(enode_relocalisation_test LABEL integration SOURCES relocalisation_test.cc
  DEPS dslam_enode_app dslam_render dslam_io dslam_geometry opencv_imgcodecs TIMEOUT 900)
dslam_test(enode_map_store_test LABEL integration LABELS fault SOURCES map_store_test.cc
  DEPS dslam_enode_app dslam_render dslam_wire dslam_io dslam_geometry TIMEOUT 900)
dslam_test(enode_live_test LABEL integration SOURCES live_test.cc
  DEPS dslam_experiment dslam_eval dslam_render dslam_camera dslam_io TIMEOUT 300)
add_dependencies(enode_live_test enode)
dslam_test(enode_lens_calibration_test LABEL integration SOURCES lens_calibration_test.cc
  DEPS dslam_enode_tracking dslam_render dslam_io dslam_camera opencv_imgcodecs TIMEOUT 600)
