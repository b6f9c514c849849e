dslam_library(dslam_eval SOURCES trajectory_eval.cc trajectory_plot.cc merge_eval.cc edge_consistency.cc
  DEPS dslam_core dslam_geometry dslam_io dslam_map opencv_core opencv_imgproc opencv_imgcodecs)
