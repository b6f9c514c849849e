dslam_test(ar_test LABEL unit SOURCES ar_test.cc object_store_test.cc DEPS dslam_ar)
