# Framing, connections, server/client and the enode's MnodeLink (Boost.Asio, header-only).
dslam_library(dslam_net
  SOURCES frame.cc send_queue.cc fragment_assembler.cc io_threads.cc endpoint.cc
          connection.cc server.cc client.cc mnode_link.cc
  DEPS dslam_core dslam_wire Boost::headers Threads::Threads)
