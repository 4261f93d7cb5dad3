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
h2r_add_test(test_durable_file SOURCES test_durable_file.cpp LIBS h2r_durable_file)

# Fuzz targets. Always: fuzz_reader.cpp replayed over the committed corpus as a test, with the
# expectations of fuzz_corpus_main.cpp.
add_executable(h2r-mcap-fuzz-corpus fuzz_corpus_main.cpp fuzz_reader.cpp fuzz_targets.cpp)
target_link_libraries(h2r-mcap-fuzz-corpus PRIVATE h2r_recording_tools)
add_test(NAME test_mcap_fuzz_corpus
         COMMAND h2r-mcap-fuzz-corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus)
# The corpus generator (rerun it when the writer's output changes).
add_executable(h2r-make-mcap-fuzz-corpus make_fuzz_corpus.cpp)
target_link_libraries(h2r-make-mcap-fuzz-corpus PRIVATE h2r_mcap)

# With H2R_FUZZ=ON and clang: libFuzzer binaries with the library sources instrumented.
#   h2r-mcap-fuzz-reader -max_total_time=300 tests/recorder/fuzz_corpus
#   h2r-mcap-fuzz-recover -max_total_time=300 tests/recorder/fuzz_corpus
option(H2R_FUZZ "Build libFuzzer targets (clang only)" OFF)
if(H2R_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "H2R_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  set(fuzz_sources)
  foreach(lib h2r_mcap h2r_recording_tools)
    get_target_property(lib_sources ${lib} SOURCES)
    get_target_property(lib_dir ${lib} SOURCE_DIR)
    list(TRANSFORM lib_sources PREPEND ${lib_dir}/)
    list(APPEND fuzz_sources ${lib_sources})
  endforeach()
  foreach(target reader recover)
    add_executable(h2r-mcap-fuzz-${target} fuzz_${target}.cpp fuzz_targets.cpp ${fuzz_sources})
    target_include_directories(h2r-mcap-fuzz-${target} PRIVATE ${lib_dir})
    target_compile_options(h2r-mcap-fuzz-${target} PRIVATE
      -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
    target_link_options(h2r-mcap-fuzz-${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(h2r-mcap-fuzz-${target} PRIVATE PkgConfig::ZSTD PkgConfig::LZ4
                          nlohmann_json::nlohmann_json)
  endforeach()
endif()

# Real processes on private DDS domains (201..230): the recorder killed with SIGKILL and
# recovered; a whole study's recordings read by the reference readers and replayed.
h2r_add_test(recorder_kill_test SOURCES recorder_kill_test.cpp
  LIBS h2r_bus h2r_mcap nlohmann_json::nlohmann_json)
set_tests_properties(recorder_kill_test PROPERTIES LABELS integration TIMEOUT 120)
h2r_add_test(study_recordings_test SOURCES study_recordings_test.cpp
  LIBS h2r_bus h2r_mcap nlohmann_json::nlohmann_json)
set_tests_properties(study_recordings_test PROPERTIES LABELS integration TIMEOUT 900)
# The recorder core's drop accounting (no DDS traffic).
h2r_add_test(test_recorder_drops SOURCES test_recorder_drops.cpp
  LIBS h2r_recorder_core h2r_recording_tools)

# The official MCAP conformance suite (tests/recorder/conformance, MIT) against h2r info, the
# reader (the path of h2r score and h2r replay), h2r recover, and the score and replay commands.
h2r_add_test(test_mcap_conformance SOURCES test_mcap_conformance.cpp
  LIBS h2r_recording_tools nlohmann_json::nlohmann_json)
set_tests_properties(test_mcap_conformance PROPERTIES TIMEOUT 300)
# The Foxglove views the recorder writes beside their sources (no DDS traffic).
h2r_add_test(test_recorder_views SOURCES test_recorder_views.cpp
  LIBS h2r_recorder_core h2r_recording_tools)
# The recorder core against floods: files only for requested episodes, at most max_open_files.
h2r_add_test(test_recorder_bounds SOURCES test_recorder_bounds.cpp
  LIBS h2r_recorder_core h2r_mcap)
