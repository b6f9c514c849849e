dslam_test(dslam_optimisation_test LABEL unit
  SOURCES pose_graph_optimiser_test.cc pose_graph_parts_test.cc
  DEPS dslam_optimisation dslam_geometry Ceres::ceres)
