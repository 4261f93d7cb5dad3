# h2r-trust-tracker: per-participant trust state (tracker.*) and the study's trust analysis
# (trust_stats.*, also behind `h2r trust-stats`). Core library, no DDS; the process's main.cpp
# is wired by the lead when it lands.
add_library(h2r_trust trust_stats.cpp tracker.cpp)
target_include_directories(h2r_trust PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_trust PUBLIC h2r_messages nlohmann_json::nlohmann_json
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(h2r_trust SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  add_executable(h2r-trust-tracker main.cpp)
  target_link_libraries(h2r-trust-tracker PRIVATE h2r_trust CLI11::CLI11)
  if(TARGET h2r_bus)
    target_link_libraries(h2r-trust-tracker PRIVATE h2r_bus)
  endif()
endif()
