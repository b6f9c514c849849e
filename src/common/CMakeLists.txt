# One library per folder; each depends only on the folders listed before it.
foreach(lib core geometry camera image concurrency map io eval features wire net)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()
