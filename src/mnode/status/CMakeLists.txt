dslam_library(dslam_mnode_status SOURCES status_report.cc status_screen.cc DEPS dslam_commands dslam_core)
