add_library(dslam_map INTERFACE)
target_include_directories(dslam_map INTERFACE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dslam_map INTERFACE dslam_geometry dslam_camera opencv_core)
