find_package(benchmark QUIET)
if(benchmark_FOUND)
  dslam_executable(enode_tracking_benchmark SOURCES tracking_benchmark.cc
    DEPS dslam_enode_tracking benchmark::benchmark)
endif()
if(benchmark_FOUND)
  dslam_executable(enode_window_benchmark SOURCES window_benchmark.cc
    DEPS dslam_enode_window benchmark::benchmark)
endif()
if(benchmark_FOUND)
  dslam_executable(enode_depth_filter_benchmark SOURCES depth_filter_benchmark.cc
    DEPS dslam_enode_mapping benchmark::benchmark)
endif()
