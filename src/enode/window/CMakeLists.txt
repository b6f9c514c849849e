dslam_library(dslam_enode_window SOURCES photometric_window.cc depth_change.cc
  DEPS dslam_image dslam_camera dslam_geometry dslam_core)
target_link_libraries(dslam_enode_window PRIVATE Ceres::ceres)
