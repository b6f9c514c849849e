dslam_executable(dslam-wire-stats SOURCES main.cc
  DEPS dslam_mnode dslam_wire dslam_core opencv_imgcodecs)
