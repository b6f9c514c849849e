dslam_test(fusion_graph_test LABEL unit SOURCES fusion_graph_test.cc DEPS dslam_fusion_graph)
