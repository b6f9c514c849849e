find_package(benchmark REQUIRED)
dslam_executable(dslam_features_bench SOURCES feature_matching_bench.cc
  DEPS dslam_features dslam_test_textured_scene benchmark::benchmark)
