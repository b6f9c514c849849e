dslam_library(dslam_io SOURCES trajectory_io.cc ply_io.cc sequence_reader.cc v4l2_camera.cc
  pixel_format.cc paced_source.cc
  DEPS dslam_core dslam_geometry opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
