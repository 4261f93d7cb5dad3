add_executable(h2r-bench-model model_bench.cpp)
target_link_libraries(h2r-bench-model PRIVATE h2r_model CLI11::CLI11)

add_executable(h2r-bench-attention-peak attention_peak_bench.cpp)
target_link_libraries(h2r-bench-attention-peak PRIVATE h2r_model CLI11::CLI11)
target_compile_definitions(h2r-bench-attention-peak PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
