# One library per folder (STYLE.md "Layout"); each depends only on common/ and the folders
# listed before it.
foreach(lib optimisation constraint_search tracking mapping merge collab pipeline ar input)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt)
    add_subdirectory(${lib})
  endif()
endforeach()
