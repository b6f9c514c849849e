dslam_library(dslam_ar SOURCES ar_renderer.cc object_placement.cc ar_script.cc
  DEPS dslam_map opencv_core opencv_imgproc)
