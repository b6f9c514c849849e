dslam_test(io_test LABEL unit SOURCES io_test.cc DEPS dslam_io opencv_imgcodecs)
