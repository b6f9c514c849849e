dslam_library(dslam_merge SOURCES joined_map.cc DEPS dslam_map dslam_core)
