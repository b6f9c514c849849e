dslam_library(dslam_overlap_detection SOURCES overlap_detector.cc
  DEPS dslam_features dslam_map dslam_concurrency dslam_core)
