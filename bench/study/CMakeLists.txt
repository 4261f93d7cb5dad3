# Frame-by-frame digests of recordings, to show that two studies of one seed drew the same pixels.
add_executable(h2r-bench-frames-digest frames_digest.cpp)
target_link_libraries(h2r-bench-frames-digest PRIVATE h2r_bus h2r_mcap)
