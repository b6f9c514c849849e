dslam_test(geometry_test LABEL unit SOURCES geometry_test.cc DEPS dslam_geometry)
