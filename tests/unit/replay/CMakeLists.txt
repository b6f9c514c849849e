dslam_test(fleet_plan_test LABEL unit SOURCES fleet_plan_test.cc DEPS dslam_replay)
