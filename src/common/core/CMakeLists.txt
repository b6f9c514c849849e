find_package(ZLIB REQUIRED)
dslam_library(dslam_core SOURCES logging.cc flags.cc json.cc file_format.cc
  DEPS glog::glog Threads::Threads ZLIB::ZLIB)
