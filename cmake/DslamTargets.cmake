# Helpers shared by every CMakeLists.txt of the project: warnings and sanitizer flags per
# target (no global flags), and one-line library/executable/test declarations.

function(dslam_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(DSLAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(DSLAM_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(DSLAM_TSAN)
    target_compile_options(${target} PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=thread)
  endif()
endfunction()

# dslam_library(NAME SOURCES a.cc b.cc DEPS x y)
function(dslam_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  dslam_target_options(${name})
endfunction()

# dslam_executable(NAME SOURCES a.cc DEPS x y)
function(dslam_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  dslam_target_options(${name})
endfunction()

# dslam_test(NAME LABEL unit|integration|e2e SOURCES a_test.cc DEPS x y [TIMEOUT s])
function(dslam_test name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    DSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  dslam_target_options(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # Sanitizer builds run several times slower (scripts/run-sanitizers.sh sets the scale).
  math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * ${DSLAM_TEST_TIMEOUT_SCALE}")
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABEL}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS)
  # A list value cannot pass through gtest_discover_tests' PROPERTIES: all labels are set by
  # a file that ctest includes after the discovered tests.
  if(ARG_LABELS)
    set(labels ${ARG_LABEL} ${ARG_LABELS})
    set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${labels_file}
      "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
  endif()
endfunction()
