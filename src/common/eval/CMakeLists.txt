dslam_library(dslam_eval SOURCES trajectory_eval.cc trajectory_plot.cc merge_eval.cc
  DEPS dslam_core dslam_geometry dslam_io opencv_core opencv_imgproc opencv_imgcodecs)
