add_executable(h2r-bench-model model_bench.cpp)
target_link_libraries(h2r-bench-model PRIVATE h2r_model CLI11::CLI11)
