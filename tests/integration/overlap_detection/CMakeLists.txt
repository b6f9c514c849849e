dslam_test(overlap_detector_test LABEL integration SOURCES overlap_detector_test.cc
  DEPS dslam_overlap_detection dslam_render dslam_features)
dslam_test(overlap_recall_benchmark_test LABEL integration SOURCES overlap_recall_benchmark_test.cc
  DEPS dslam_recall)
# SIFT and ORB nodes in one mnode (enode --descriptor; docs/descriptors.md).
dslam_test(overlap_descriptor_types_test LABEL integration SOURCES descriptor_types_test.cc
  DEPS dslam_overlap_detection dslam_render dslam_features)
