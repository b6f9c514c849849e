add_library(dslam_fault_proxy STATIC fault_proxy.cc)
target_include_directories(dslam_fault_proxy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dslam_fault_proxy PUBLIC Threads::Threads)

dslam_test(fault_delivery_test LABEL integration LABELS fault SOURCES fault_delivery_test.cc
  DEPS dslam_mnode dslam_fault_proxy dslam_net_testing dslam_wire_testing TIMEOUT 120)
dslam_test(fault_process_test LABEL integration LABELS fault SOURCES fault_process_test.cc
  DEPS dslam_net dslam_net_testing dslam_wire_testing TIMEOUT 120)
add_dependencies(fault_process_test mnode)
