dslam_test(geometry_test LABEL unit SOURCES geometry_test.cc ray_sim3_test.cc DEPS dslam_geometry)
