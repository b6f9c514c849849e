# Wire format: the only library that sees generated protobuf code.
find_package(ZLIB REQUIRED)
dslam_library(dslam_wire
  SOURCES messages.cc keyframe_codec.cc convert_basic.cc convert_keyframe.cc convert_map.cc
          codec.cc keyframe_file.cc map_file.cc
  DEPS dslam_core dslam_map dslam_proto ZLIB::ZLIB opencv_core opencv_imgcodecs opencv_imgproc)
