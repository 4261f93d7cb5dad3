add_executable(h2r-bench-latency latency_bench.cpp)
target_compile_definitions(h2r-bench-latency PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(h2r-bench-latency PRIVATE h2r_front h2r_renderer_core h2r_render h2r_sim
                                               h2r_bus CLI11::CLI11)
