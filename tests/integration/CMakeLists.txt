# One folder per part of src/ or tools/; each declares its own targets.
add_subdirectory(collab)
add_subdirectory(enode)
add_subdirectory(faults)
add_subdirectory(mnode)
add_subdirectory(net)
add_subdirectory(overlap_detection)
add_subdirectory(replay)
add_subdirectory(security)
