# Framing, connections, server/client and the enode's MnodeLink (Boost.Asio, header-only),
# shared-key handshake authentication (OpenSSL libcrypto: HMAC-SHA256, RAND_bytes) and
# optional TLS for the links (Boost.Asio SSL over OpenSSL libssl).
find_package(OpenSSL REQUIRED)
dslam_library(dslam_net
  SOURCES frame.cc send_queue.cc fragment_assembler.cc io_threads.cc endpoint.cc auth.cc
          rate_limiter.cc outbox.cc tls.cc stream.cc connection.cc server.cc client.cc
          mnode_link.cc
  DEPS dslam_core dslam_wire Boost::headers Threads::Threads OpenSSL::SSL OpenSSL::Crypto)
