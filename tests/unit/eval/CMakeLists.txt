dslam_test(eval_test LABEL unit SOURCES eval_test.cc DEPS dslam_eval)
