# h2r-trust-tracker: per-participant trust state (tracker.*: core library, no DDS) over the
# paper's statistics (analysis/), and the process (main.cpp).
add_library(h2r_trust tracker.cpp)
target_include_directories(h2r_trust PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_trust PUBLIC h2r_analysis h2r_messages nlohmann_json::nlohmann_json)

add_executable(h2r-trust-tracker main.cpp)
target_link_libraries(h2r-trust-tracker PRIVATE h2r_trust h2r_bus)
