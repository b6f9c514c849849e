dslam_test(status_screen_test LABEL unit SOURCES status_screen_test.cc DEPS dslam_mnode_status)
