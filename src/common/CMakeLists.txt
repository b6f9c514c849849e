# One library per folder; each depends only on the folders listed before it.
foreach(lib core geometry camera image concurrency map io eval features wire net)
  add_subdirectory(${lib})
endforeach()
