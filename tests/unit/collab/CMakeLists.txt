dslam_test(collab_hub_test LABEL unit SOURCES collab_hub_test.cc DEPS dslam_enode_collab)
