# recorder/: the MCAP library (h2r_mcap) and the recording tools' logic (h2r_recording_tools).

# h2r_mcap: MCAP records, writer and reader (https://mcap.dev/spec). No DDS.
add_library(h2r_mcap
  mcap/status.cpp
  mcap/crc32.cpp
  mcap/codec.cpp
  mcap/compression.cpp
  mcap/writer.cpp
  mcap/reader.cpp
)
target_include_directories(h2r_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4 ZLIB::ZLIB)

# h2r_recording_tools: the logic of `h2r info` and `h2r recover` (the CLI lives in services/h2r).
add_library(h2r_recording_tools info.cpp recover.cpp)
target_include_directories(h2r_recording_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_recording_tools PUBLIC h2r_mcap nlohmann_json::nlohmann_json)

# h2r_durable_file: write under a temporary name, sync, rename (study outputs, recordings).
add_library(h2r_durable_file durable_file.cpp)
target_include_directories(h2r_durable_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
