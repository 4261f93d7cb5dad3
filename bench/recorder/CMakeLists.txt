# MCAP write throughput (prints one JSON line).
add_executable(h2r-bench-mcap-write mcap_write_bench.cpp)
target_link_libraries(h2r-bench-mcap-write PRIVATE h2r_mcap CLI11::CLI11 nlohmann_json::nlohmann_json)
