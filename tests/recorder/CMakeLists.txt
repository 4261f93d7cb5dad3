# Tests of recorder/: the MCAP library and the recording tools.

# Real Cyclone-serialized h2r samples (test fixture).
add_library(h2r_recorder_test_samples STATIC cyclone_cdr.cpp h2r_samples.cpp)
target_link_libraries(h2r_recorder_test_samples PUBLIC h2r_idl CycloneDDS::ddsc
                      nlohmann_json::nlohmann_json)
target_include_directories(h2r_recorder_test_samples PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(h2r_recorder_test_samples PRIVATE
  H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

h2r_add_test(test_mcap_reference_readers
  SOURCES test_reference_readers.cpp
  LIBS h2r_mcap h2r_recorder_test_samples nlohmann_json::nlohmann_json)

h2r_add_test(test_mcap SOURCES test_mcap.cpp LIBS h2r_mcap)

h2r_add_test(test_recording_tools SOURCES test_tools.cpp LIBS h2r_recording_tools)

# Reader fuzz target. Always: replayed over the committed corpus as a test.
add_executable(h2r-mcap-fuzz-corpus fuzz_corpus_main.cpp fuzz_reader.cpp)
target_link_libraries(h2r-mcap-fuzz-corpus PRIVATE h2r_mcap)
add_test(NAME test_mcap_fuzz_corpus
         COMMAND h2r-mcap-fuzz-corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus)
# The corpus generator (rerun it when the writer's output changes).
add_executable(h2r-make-mcap-fuzz-corpus make_fuzz_corpus.cpp)
target_link_libraries(h2r-make-mcap-fuzz-corpus PRIVATE h2r_mcap)

# With H2R_FUZZ=ON and clang: a libFuzzer binary with the reader sources instrumented.
#   h2r-mcap-fuzz -max_total_time=300 tests/recorder/fuzz_corpus
option(H2R_FUZZ "Build libFuzzer targets (clang only)" OFF)
if(H2R_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "H2R_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  get_target_property(mcap_sources h2r_mcap SOURCES)
  get_target_property(mcap_dir h2r_mcap SOURCE_DIR)
  list(TRANSFORM mcap_sources PREPEND ${mcap_dir}/)
  add_executable(h2r-mcap-fuzz fuzz_reader.cpp ${mcap_sources})
  target_include_directories(h2r-mcap-fuzz PRIVATE ${mcap_dir})
  target_compile_options(h2r-mcap-fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
  target_link_options(h2r-mcap-fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(h2r-mcap-fuzz PRIVATE PkgConfig::ZSTD PkgConfig::LZ4)
endif()
