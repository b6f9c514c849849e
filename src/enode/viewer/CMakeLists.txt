# Seeing the map: scenes and software snapshots (no display), the viz window (only this
# library links opencv_viz; without libopencv-viz-dev --viewer reports that), the object
# the app wires in (keyframe dumps, snapshots, viewer), and the AR window (its picture drawn
# without a display; the highgui window, the only library linking opencv_highgui).
dslam_library(dslam_map_scene SOURCES map_scene.cc map_snapshot.cc
  DEPS dslam_map dslam_camera opencv_core opencv_imgproc opencv_imgcodecs)

# The windows' X11 helpers: the display check/hold and the error handler. Xlib only here:
# its macros must not meet the project's headers.
find_package(X11)
dslam_library(dslam_x11 SOURCES x11_display.cc x11_errors.cc DEPS dslam_core)
if(X11_FOUND)
  target_link_libraries(dslam_x11 PRIVATE X11::X11)
  target_compile_definitions(dslam_x11 PRIVATE DSLAM_HAVE_X11)
endif()

find_package(OpenCV 4 QUIET COMPONENTS viz)
dslam_library(dslam_map_viewer SOURCES map_viewer.cc DEPS dslam_map_scene dslam_x11 dslam_core)
if(OpenCV_viz_FOUND OR TARGET opencv_viz)
  target_link_libraries(dslam_map_viewer PRIVATE opencv_viz)
  target_compile_definitions(dslam_map_viewer PRIVATE DSLAM_HAVE_VIZ)
else()
  message(STATUS "OpenCV viz not found: enode --viewer is disabled (apt install libopencv-viz-dev)")
endif()

dslam_library(dslam_map_visuals SOURCES map_visuals.cc
  DEPS dslam_map_viewer dslam_map_scene dslam_wire dslam_concurrency dslam_core)

dslam_library(dslam_ar_view SOURCES ar_view.cc DEPS dslam_ar dslam_camera opencv_core opencv_imgproc)
# The display is checked (dslam_x11) before highgui's Qt backend, which aborts without one.
dslam_library(dslam_ar_window SOURCES ar_window.cc DEPS dslam_ar_view dslam_x11 dslam_core opencv_highgui)
