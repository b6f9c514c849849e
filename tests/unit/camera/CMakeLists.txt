dslam_test(camera_test LABEL unit SOURCES camera_test.cc DEPS dslam_camera opencv_calib3d)
