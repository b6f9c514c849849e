dslam_test(core_test LABEL unit SOURCES core_test.cc DEPS dslam_core dslam_concurrency)
