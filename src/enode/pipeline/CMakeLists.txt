dslam_library(dslam_enode_pipeline
  SOURCES tracking_stage.cc mapping_stage.cc backend_stages.cc input_stage.cc outputs.cc map_store.cc
          record_stage.cc status_line.cc pose_oracle.cc
  DEPS dslam_enode_tracking dslam_enode_mapping dslam_enode_window dslam_constraint_search dslam_optimisation dslam_features dslam_io
       dslam_concurrency dslam_map dslam_wire dslam_camera dslam_core opencv_imgcodecs)
