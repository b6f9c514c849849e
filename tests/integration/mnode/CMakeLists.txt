dslam_test(mnode_app_test LABEL integration SOURCES mnode_app_test.cc
  DEPS dslam_mnode dslam_net_testing dslam_wire_testing TIMEOUT 120)
dslam_test(mnode_process_test LABEL integration SOURCES mnode_process_test.cc
  DEPS dslam_net_testing TIMEOUT 120)
add_dependencies(mnode_process_test mnode)
dslam_test(mnode_status_test LABEL integration SOURCES mnode_status_test.cc
  DEPS dslam_mnode dslam_net_testing dslam_wire_testing TIMEOUT 120)
dslam_test(mnode_web_test LABEL integration SOURCES mnode_web_test.cc
  DEPS dslam_mnode dslam_net_testing dslam_wire_testing TIMEOUT 120)
# Headless Chromium on the web view (skipped without chromium).
dslam_test(mnode_browser_test LABEL integration SOURCES mnode_browser_test.cc
  DEPS dslam_mnode dslam_net_testing dslam_render dslam_features TIMEOUT 180)
# The terminal status in tmux (skipped without tmux).
dslam_test(mnode_tmux_test LABEL integration SOURCES mnode_tmux_test.cc
  DEPS dslam_net_testing dslam_wire_testing TIMEOUT 120)
add_dependencies(mnode_tmux_test mnode)
dslam_test(overlap_shedding_test LABEL integration SOURCES overlap_shedding_test.cc
  DEPS dslam_mnode dslam_render dslam_features TIMEOUT 60)
