# Test helper shared with tests/unit/constraint_search: a rendered textured plane with
# exact semi-dense depth.
add_library(dslam_test_textured_scene STATIC textured_scene.cc)
target_include_directories(dslam_test_textured_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dslam_test_textured_scene PUBLIC dslam_map dslam_camera opencv_imgproc)
dslam_target_options(dslam_test_textured_scene)

dslam_test(dslam_features_test LABEL unit
  SOURCES feature_extraction_test.cc ransac_sim3_test.cc keyframe_database_test.cc
          keyframe_match_test.cc kd_forest_test.cc
  DEPS dslam_features dslam_test_textured_scene)
