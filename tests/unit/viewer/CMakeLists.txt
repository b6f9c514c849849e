dslam_test(map_snapshot_test LABEL unit SOURCES map_snapshot_test.cc
  DEPS dslam_map_visuals dslam_map_scene dslam_wire opencv_imgcodecs)
# The viewer needs a display: its tests skip without one, and when xvfb-run is installed
# (scripts/install-deps.sh) the whole binary also runs once under a virtual X server.
dslam_test(map_viewer_test LABEL unit SOURCES map_viewer_test.cc
  DEPS dslam_map_viewer opencv_imgcodecs TIMEOUT 120)
find_program(DSLAM_XVFB_RUN xvfb-run)
if(DSLAM_XVFB_RUN)
  add_test(NAME map_viewer_test_xvfb
    COMMAND ${DSLAM_XVFB_RUN} -a -s "-screen 0 1280x1024x24" $<TARGET_FILE:map_viewer_test>)
  set_tests_properties(map_viewer_test_xvfb PROPERTIES LABELS unit TIMEOUT 120)
endif()
