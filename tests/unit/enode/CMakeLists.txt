dslam_test(enode_direct_tracker_test LABEL unit SOURCES direct_tracker_test.cc
  DEPS dslam_enode_tracking)
dslam_test(enode_vignette_test LABEL unit SOURCES vignette_test.cc
  DEPS dslam_enode_tracking dslam_camera)
dslam_test(enode_depth_map_test LABEL unit SOURCES depth_map_test.cc DEPS dslam_enode_mapping)
dslam_test(enode_two_view_initializer_test LABEL unit SOURCES two_view_initializer_test.cc
  DEPS dslam_enode_tracking)
dslam_test(enode_live_input_test LABEL unit SOURCES live_input_test.cc
  DEPS dslam_enode_pipeline dslam_io dslam_camera)
dslam_test(enode_depth_change_test LABEL unit SOURCES depth_change_test.cc DEPS dslam_enode_window)
dslam_test(enode_photometric_window_test LABEL unit SOURCES photometric_window_test.cc
  DEPS dslam_enode_window)
dslam_test(enode_frame_poses_test LABEL unit SOURCES frame_poses_test.cc DEPS dslam_enode_pipeline)
dslam_test(enode_pose_oracle_test LABEL unit SOURCES pose_oracle_test.cc DEPS dslam_enode_pipeline)
dslam_test(enode_optimisation_stage_test LABEL unit SOURCES optimisation_stage_test.cc
  DEPS dslam_enode_pipeline dslam_merge)
dslam_test(enode_app_input_test LABEL unit SOURCES app_input_test.cc DEPS dslam_enode_app)
