dslam_test(joined_map_test LABEL unit SOURCES joined_map_test.cc DEPS dslam_merge dslam_optimisation)
