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
