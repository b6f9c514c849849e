# FLANN's C++ API is header-only; it needs lz4 (serialisation) and nothing else. The
# pkg-config file also drags in HDF5/MPI, which we do not use, so find the pieces directly.
find_path(DSLAM_FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
find_library(DSLAM_LZ4_LIBRARY lz4 REQUIRED)
if(NOT TARGET dslam_flann)
  add_library(dslam_flann INTERFACE)
  target_include_directories(dslam_flann SYSTEM INTERFACE ${DSLAM_FLANN_INCLUDE_DIR})
  target_link_libraries(dslam_flann INTERFACE ${DSLAM_LZ4_LIBRARY})
endif()

dslam_library(dslam_features
  SOURCES feature_extraction.cc descriptor_matching.cc ransac_sim3.cc keyframe_match.cc
          keyframe_database.cc kd_forest.cc
  DEPS dslam_map dslam_geometry dslam_camera opencv_core opencv_features2d)
target_link_libraries(dslam_features PRIVATE dslam_flann)
