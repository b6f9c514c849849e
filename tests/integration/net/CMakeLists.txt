add_library(dslam_net_testing STATIC net_test_util.cc)
target_include_directories(dslam_net_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dslam_net_testing PUBLIC dslam_net)

dslam_test(net_server_client_test LABEL integration SOURCES server_client_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
dslam_test(net_robustness_test LABEL integration SOURCES robustness_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
dslam_test(net_priority_test LABEL integration SOURCES priority_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
