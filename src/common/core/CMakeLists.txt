dslam_library(dslam_core SOURCES logging.cc flags.cc DEPS glog::glog Threads::Threads)
