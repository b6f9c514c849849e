dslam_library(dslam_image SOURCES image_pyramid.cc DEPS dslam_core Eigen3::Eigen opencv_core opencv_imgproc)
