dslam_library(dslam_constraint_search
  SOURCES constraint_search.cc relocalisation.cc edge_information.cc
  DEPS dslam_features dslam_map dslam_core opencv_calib3d)
