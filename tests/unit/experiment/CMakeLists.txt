dslam_test(real_score_test LABEL unit SOURCES real_score_test.cc DEPS dslam_experiment dslam_eval)
