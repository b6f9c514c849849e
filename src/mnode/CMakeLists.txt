# Module libraries (fusion_graph is owned by the overlap/fusion work; keep this line).
add_subdirectory(fusion_graph)
