find_package(benchmark REQUIRED)
dslam_executable(net_bench SOURCES net_bench.cc
  DEPS dslam_net dslam_wire_testing benchmark::benchmark)
