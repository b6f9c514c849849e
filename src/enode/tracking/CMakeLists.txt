dslam_library(dslam_enode_tracking
  SOURCES tracking_reference.cc direct_tracker.cc two_view_initializer.cc vignette_estimator.cc
          lens_self_calibration.cc
  DEPS dslam_image dslam_camera dslam_geometry dslam_map dslam_core
       opencv_core opencv_imgproc opencv_calib3d opencv_video Ceres::ceres)
