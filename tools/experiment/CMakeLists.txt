dslam_library(dslam_experiment SOURCES process.cc collab_run.cc ar_score.cc report_plot.cc
  real_score.cc real_run.cc
  DEPS dslam_render dslam_eval dslam_io dslam_core opencv_imgproc opencv_imgcodecs)
target_include_directories(dslam_experiment PUBLIC ${PROJECT_SOURCE_DIR}/tools)
# The overlap recall benchmark (dslam-experiment recall; tests/integration/overlap_detection).
dslam_library(dslam_recall SOURCES recall_benchmark.cc
  DEPS dslam_render dslam_overlap_detection dslam_features dslam_wire dslam_core opencv_imgproc)
target_include_directories(dslam_recall PUBLIC ${PROJECT_SOURCE_DIR}/tools)
# Descriptor costs and relocalisation runs (dslam-experiment features / reloc, docs/descriptors.md).
dslam_executable(dslam-experiment SOURCES main.cc descriptor_cost.cc reloc_run.cc
  DEPS dslam_experiment dslam_recall dslam_ar dslam_features dslam_wire)
