dslam_test(collab_ar_peer_test LABEL integration SOURCES ar_peer_test.cc
  DEPS dslam_enode_collab dslam_net TIMEOUT 120)
