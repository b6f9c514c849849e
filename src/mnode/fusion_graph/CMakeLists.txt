dslam_library(dslam_fusion_graph SOURCES fusion_graph.cc DEPS dslam_geometry dslam_map)
