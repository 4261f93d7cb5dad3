# h2r-trust-tracker: per-participant trust state (tracker.*) and the study's trust analysis
# (trust_stats.*, also behind `h2r trust-stats`). Core library, no DDS, and the
# process (main.cpp).
add_library(h2r_trust trust_stats.cpp tracker.cpp)
target_include_directories(h2r_trust PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_trust PUBLIC h2r_messages nlohmann_json::nlohmann_json
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(h2r_trust SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

add_executable(h2r-trust-tracker main.cpp)
target_link_libraries(h2r-trust-tracker PRIVATE h2r_trust h2r_bus)
