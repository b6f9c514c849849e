# The mnode daemon: module libraries, then the app that wires them, then the executable.
add_subdirectory(fusion_graph)
add_subdirectory(overlap_detection)
add_subdirectory(commands)
add_subdirectory(status)
add_subdirectory(http)

dslam_library(dslam_mnode
  SOURCES app.cc app_status.cc app_view.cc overlap_module.cc input/input_module.cc input/keyframe_store.cc
          state/state_store.cc
  DEPS dslam_core dslam_concurrency dslam_map dslam_wire dslam_net dslam_commands
       dslam_overlap_detection dslam_mnode_status dslam_mnode_http)

dslam_executable(mnode SOURCES main.cc DEPS dslam_mnode)
