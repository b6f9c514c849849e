dslam_test(core_test LABEL unit SOURCES core_test.cc DEPS dslam_core dslam_concurrency)
dslam_test(file_format_test LABEL unit SOURCES file_format_test.cc DEPS dslam_core)
dslam_test(union_find_test LABEL unit SOURCES union_find_test.cc DEPS dslam_core)
