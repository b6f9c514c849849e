# The mnode daemon. Later modules (overlap_detection/, fusion_graph/, commands/) add their
# own CMakeLists.txt and are picked up below; the app wires them through KeyframeSink and
# CommandChannel.
dslam_library(dslam_mnode
  SOURCES app.cc app_event_log.cc input/input_module.cc input/keyframe_store.cc
  DEPS dslam_core dslam_concurrency dslam_map dslam_wire dslam_net)

foreach(module overlap_detection fusion_graph commands)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

dslam_executable(mnode SOURCES main.cc DEPS dslam_mnode)
