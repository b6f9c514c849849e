dslam_test(fleet_replay_test LABEL integration SOURCES fleet_replay_test.cc
  DEPS dslam_replay dslam_render dslam_features TIMEOUT 180)
