dslam_library(dslam_commands SOURCES event_log.cc command_planner.cc
  DEPS dslam_fusion_graph dslam_overlap_detection dslam_map dslam_core)
