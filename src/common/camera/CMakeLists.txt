dslam_library(dslam_camera SOURCES pinhole_camera.cc calibration_io.cc vignette.cc
  DEPS dslam_core Eigen3::Eigen opencv_core opencv_imgproc opencv_calib3d)
