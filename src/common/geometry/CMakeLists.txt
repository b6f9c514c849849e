dslam_library(dslam_geometry SOURCES lie.cc umeyama.cc sim3_manifold.cc
  DEPS dslam_core Eigen3::Eigen Ceres::ceres)
