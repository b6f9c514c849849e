# One folder per part of src/ or tools/; each declares its own targets.
add_subdirectory(collab)
