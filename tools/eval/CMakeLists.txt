dslam_executable(dslam-eval SOURCES main.cc DEPS dslam_eval dslam_io dslam_wire dslam_core)
