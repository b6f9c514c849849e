# libFuzzer targets (configure with -DDSLAM_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++).
# Run: build-fuzz/bin/frame_decoder_fuzz -max_total_time=60 corpus/ (or message_fuzz).
# ctest -L fuzz runs each for a bounded time (DSLAM_FUZZ_SECONDS, default 60) from a fixed seed,
# starting from generated seeds (write_seeds) and the inputs it once crashed on (regressions/,
# also replayed by the normal build's security_*_fuzz_test).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "DSLAM_FUZZ needs clang; fuzz targets skipped")
  return()
endif()
# Coverage instrumentation for the code under test.
foreach(lib dslam_net dslam_wire)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
endforeach()
dslam_executable(frame_decoder_fuzz SOURCES frame_decoder_fuzz.cc DEPS dslam_net dslam_wire)
target_compile_options(frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
dslam_executable(message_fuzz SOURCES message_fuzz.cc DEPS dslam_wire)
target_compile_options(message_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(message_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
set(DSLAM_FUZZ_SECONDS 60 CACHE STRING "seconds each libFuzzer target runs under ctest -L fuzz")
dslam_executable(write_seeds SOURCES write_seeds.cc fuzz_seeds.cc DEPS dslam_net dslam_wire dslam_wire_testing)
target_link_options(write_seeds PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus)
add_test(NAME Fuzz.seeds COMMAND write_seeds ${corpus})
set_tests_properties(Fuzz.seeds PROPERTIES LABELS "fuzz;security" FIXTURES_SETUP fuzz_corpus)
foreach(target frame_decoder_fuzz message_fuzz)
  string(REPLACE "_fuzz" "" name ${target})
  add_test(NAME Fuzz.${target} COMMAND ${target} -max_total_time=${DSLAM_FUZZ_SECONDS} -seed=1
           -print_final_stats=1 ${corpus}/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(Fuzz.${target} PROPERTIES LABELS "fuzz;security" FIXTURES_REQUIRED fuzz_corpus
                       TIMEOUT 600 ENVIRONMENT "UBSAN_OPTIONS=halt_on_error=1")
endforeach()
