# Synthetic dataset renderer: library (used by tests) + the dslam-render tool.
dslam_library(dslam_render
  SOURCES texture.cc scene.cc rasteriser.cc paths.cc overlap.cc sensor.cc
          dataset_writer.cc dataset_metadata.cc board.cc
  DEPS dslam_core dslam_geometry dslam_camera dslam_io opencv_core opencv_imgproc
       opencv_imgcodecs)
target_include_directories(dslam_render PUBLIC ${PROJECT_SOURCE_DIR}/tools)

dslam_executable(dslam-render SOURCES main.cc DEPS dslam_render)
