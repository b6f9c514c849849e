# Keyframe diagnostics: pictures of dumped keyframes and of the pairs behind merges.
dslam_library(dslam_inspect SOURCES keyframe_inspect.cc merge_pairs.cc
  DEPS dslam_features dslam_map dslam_core opencv_imgproc)
target_include_directories(dslam_inspect PUBLIC ${PROJECT_SOURCE_DIR}/tools)
dslam_executable(dslam-inspect SOURCES main.cc DEPS dslam_inspect dslam_wire opencv_imgcodecs)
