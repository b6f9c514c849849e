dslam_library(dslam_optimisation SOURCES pose_graph_optimiser.cc pose_graph_parts.cc
  DEPS dslam_map dslam_geometry dslam_core)
target_link_libraries(dslam_optimisation PRIVATE Ceres::ceres)
