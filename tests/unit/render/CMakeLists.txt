dslam_test(render_scene_test LABEL unit
  SOURCES render_projection_test.cc render_determinism_test.cc
  DEPS dslam_render opencv_imgproc)
dslam_test(render_paths_test LABEL unit
  SOURCES render_paths_test.cc render_overlap_test.cc
  DEPS dslam_render)
dslam_test(render_dataset_test LABEL unit
  SOURCES render_dataset_test.cc
  DEPS dslam_render dslam_io dslam_camera opencv_imgcodecs)
