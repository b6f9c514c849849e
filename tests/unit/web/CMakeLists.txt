dslam_test(web_view_test LABEL unit SOURCES web_view_test.cc DEPS dslam_mnode_http)
