dslam_test(state_store_test LABEL unit SOURCES state_store_test.cc DEPS dslam_mnode)
