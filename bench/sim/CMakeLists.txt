# h2r-bench-sim: real-time factor of 1 kHz episodes and the outcome-rate grid.
add_executable(h2r-bench-sim bench_sim.cpp)
target_link_libraries(h2r-bench-sim PRIVATE h2r_sim nlohmann_json::nlohmann_json)
