# Camera calibration from board views: the library (unit tested) and the dslam-calibrate tool.
dslam_library(dslam_calibrate SOURCES board_detection.cc view_diversity.cc calibration.cc
  DEPS dslam_camera dslam_core opencv_core opencv_imgproc opencv_calib3d)
target_include_directories(dslam_calibrate PUBLIC ${PROJECT_SOURCE_DIR}/tools)
# ChArUco boards need OpenCV's aruco contrib module (Debian: libopencv-contrib-dev).
find_package(OpenCV 4 QUIET COMPONENTS aruco)
if(OpenCV_aruco_FOUND OR TARGET opencv_aruco)
  target_link_libraries(dslam_calibrate PRIVATE opencv_aruco)
  target_compile_definitions(dslam_calibrate PRIVATE DSLAM_HAVE_ARUCO)
else()
  message(STATUS "OpenCV aruco not found: dslam-calibrate --board charuco is disabled")
endif()

# The window (--show) checks the display first (dslam_x11): highgui's Qt backend aborts without one.
dslam_executable(dslam-calibrate SOURCES main.cc
  DEPS dslam_calibrate dslam_io dslam_x11 opencv_highgui opencv_imgcodecs)
