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

# The AR window: its picture without a display; the real window, with clicks and keys
# injected through the X server (XTest, libxtst-dev), skipped without a display and run once
# more under xvfb-run like the viewer.
dslam_test(ar_view_test LABEL unit SOURCES ar_view_test.cc DEPS dslam_ar_view dslam_enode_tracking)
find_package(X11)
if(X11_FOUND AND X11_Xtst_FOUND)
  dslam_test(ar_window_test LABEL unit SOURCES ar_window_test.cc x_session.cc
    DEPS dslam_ar_window dslam_enode_collab dslam_enode_tracking dslam_render dslam_features
         X11::X11 X11::Xtst TIMEOUT 180)
  if(DSLAM_XVFB_RUN)
    add_test(NAME ar_window_test_xvfb
      COMMAND ${DSLAM_XVFB_RUN} -a -s "-screen 0 1280x1024x24" $<TARGET_FILE:ar_window_test>)
    set_tests_properties(ar_window_test_xvfb PROPERTIES LABELS unit TIMEOUT 180)
  endif()
else()
  message(STATUS "X11 XTest not found: no AR window test (apt install libxtst-dev)")
endif()
