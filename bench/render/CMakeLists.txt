# h2r-bench-render: frames per second of the renderer on the kitchen scene with the arm moving.
if(TARGET h2r_render_offline)
  add_executable(h2r-bench-render render_bench.cpp)
  target_link_libraries(h2r-bench-render PRIVATE h2r_render_offline CLI11::CLI11)
endif()
