dslam_library(dslam_enode_mapping SOURCES epipolar_stereo.cc depth_map.cc
  DEPS dslam_image dslam_camera dslam_geometry dslam_core)
