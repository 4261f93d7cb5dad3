add_library(h2r_recorder_core recorder.cpp)
target_include_directories(h2r_recorder_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_recorder_core PUBLIC h2r_bus h2r_mcap h2r_foxglove h2r_durable_file
                                               Threads::Threads)

add_executable(h2r-recorder main.cpp)
target_link_libraries(h2r-recorder PRIVATE h2r_recorder_core h2r_bus)
