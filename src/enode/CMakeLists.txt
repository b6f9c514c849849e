add_subdirectory(ar)
