find_package(benchmark REQUIRED)
dslam_executable(ray_sim3_bench SOURCES ray_sim3_bench.cc DEPS dslam_geometry benchmark::benchmark)
