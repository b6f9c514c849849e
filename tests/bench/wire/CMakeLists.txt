find_package(benchmark REQUIRED)
dslam_executable(journal_bench SOURCES journal_bench.cc
  DEPS dslam_wire dslam_wire_testing benchmark::benchmark)
