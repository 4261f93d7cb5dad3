# MCAP write throughput (prints one JSON line).
add_executable(h2r-bench-mcap-write mcap_write_bench.cpp)
target_link_libraries(h2r-bench-mcap-write PRIVATE h2r_mcap CLI11::CLI11 nlohmann_json::nlohmann_json)
# Sustained recording of 230 KB images by the real h2r-recorder over DDS, beside ddsperf's
# throughput and the disk's write speed (prints one JSON line and a table).
add_executable(h2r-bench-recorder recorder_bench.cpp)
target_link_libraries(h2r-bench-recorder PRIVATE h2r_bus h2r_mcap CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(h2r-bench-recorder PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           H2R_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
# Wake-up lateness of absolute-time sleeps (normal, SCHED_FIFO, sleep+spin): the floor under
# replay timing on this machine.
add_executable(h2r-bench-wake wake_bench.cpp)
target_link_libraries(h2r-bench-wake PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)
