dslam_test(collab_ar_peer_test LABEL integration SOURCES ar_peer_test.cc
  DEPS dslam_enode_collab dslam_net TIMEOUT 120)
dslam_test(collab_link_test LABEL integration SOURCES collab_link_test.cc
  DEPS dslam_enode_collab dslam_net dslam_wire_testing TIMEOUT 120)
dslam_test(collab_overflow_test LABEL integration SOURCES collab_overflow_test.cc
  DEPS dslam_enode_collab dslam_net dslam_wire_testing TIMEOUT 180)
dslam_test(collab_submap_test LABEL integration SOURCES collab_submap_test.cc
  DEPS dslam_enode_collab dslam_net TIMEOUT 120)
