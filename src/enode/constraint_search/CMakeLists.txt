dslam_library(dslam_constraint_search
  SOURCES constraint_search.cc relocalisation.cc edge_information.cc map_index.cc
          direct_refinement.cc
  DEPS dslam_enode_tracking dslam_features dslam_map dslam_core opencv_calib3d)
