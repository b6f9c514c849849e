dslam_library(dslam_enode_collab SOURCES collab_link.cc collab_state.cc collab_hub.cc DEPS dslam_merge dslam_ar dslam_optimisation dslam_net dslam_wire dslam_map dslam_core)
