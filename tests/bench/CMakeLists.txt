# One folder per part of src/ or tools/; each declares its own targets.
add_subdirectory(enode)
add_subdirectory(features)
add_subdirectory(geometry)
add_subdirectory(net)
add_subdirectory(wire)
