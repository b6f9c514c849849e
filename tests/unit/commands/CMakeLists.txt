dslam_test(command_planner_test LABEL unit SOURCES command_planner_test.cc DEPS dslam_commands)
