dslam_test(eval_test LABEL unit SOURCES eval_test.cc DEPS dslam_eval)
dslam_test(edge_consistency_test LABEL unit SOURCES edge_consistency_test.cc DEPS dslam_eval)
