dslam_library(dslam_core SOURCES logging.cc flags.cc json.cc DEPS glog::glog Threads::Threads)
