# One library per folder (STYLE.md "Layout"); each depends only on common/ and the folders
# listed before it.
foreach(lib optimisation constraint_search tracking mapping merge collab pipeline ar input)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()

# The exploring node, wired in app.cc.
dslam_library(dslam_enode_app SOURCES app.cc app_collab.cc
  DEPS dslam_enode_pipeline dslam_enode_collab dslam_ar dslam_camera dslam_io)
dslam_executable(enode SOURCES main.cc DEPS dslam_enode_app dslam_core)
