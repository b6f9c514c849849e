# libFuzzer targets (configure with -DDSLAM_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++).
# Run: build-fuzz/bin/frame_decoder_fuzz -max_total_time=60 corpus/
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
