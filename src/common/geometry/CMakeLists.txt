dslam_library(dslam_geometry SOURCES lie.cc umeyama.cc ray_sim3.cc sim3_manifold.cc
  DEPS dslam_core Eigen3::Eigen Ceres::ceres)
