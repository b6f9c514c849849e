# The mnode's web view: HTTP + WebSocket server (Boost.Beast, header-only), the page, the view's JSON.
dslam_library(dslam_mnode_http SOURCES view_state.cc event_tail.cc web_page.cc web_server.cc
  DEPS dslam_mnode_status dslam_commands dslam_net dslam_core Boost::headers Threads::Threads)
