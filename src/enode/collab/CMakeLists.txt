dslam_library(dslam_enode_collab SOURCES collab_link.cc collab_state.cc DEPS dslam_merge dslam_net dslam_wire dslam_map dslam_core)
