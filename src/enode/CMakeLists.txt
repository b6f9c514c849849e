# One library per folder (STYLE.md "Layout"); each depends only on common/ and the folders
# listed before it.
foreach(lib optimisation constraint_search tracking mapping window merge ar collab pipeline viewer)
  add_subdirectory(${lib})
endforeach()

# The exploring node, wired in app.cc.
dslam_library(dslam_enode_app SOURCES app.cc app_collab.cc app_input.cc stop_signal.cc
  DEPS dslam_enode_pipeline dslam_enode_collab dslam_ar dslam_map_visuals dslam_ar_window dslam_camera
  dslam_io)
dslam_executable(enode SOURCES main.cc DEPS dslam_enode_app dslam_core)
