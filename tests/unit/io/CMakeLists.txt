dslam_test(io_test LABEL unit SOURCES io_test.cc DEPS dslam_io opencv_imgcodecs)
dslam_test(paced_source_test LABEL unit SOURCES paced_source_test.cc DEPS dslam_io)
