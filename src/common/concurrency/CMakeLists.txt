add_library(dslam_concurrency INTERFACE)
target_include_directories(dslam_concurrency INTERFACE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dslam_concurrency INTERFACE Threads::Threads)
