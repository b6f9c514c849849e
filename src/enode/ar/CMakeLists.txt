dslam_library(dslam_ar SOURCES ar_renderer.cc object_placement.cc object_store.cc ar_script.cc ar_output.cc
  ar_interaction.cc
  DEPS dslam_map opencv_core opencv_imgproc opencv_imgcodecs)
