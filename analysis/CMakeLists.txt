# The paper's trust analysis (Table I, eq. 2, Fig. 4) as a library: used by the trust tracker,
# `h2r trust-stats` and the study's report. No DDS, no clock.
add_library(h2r_analysis trust_stats.cpp)
target_include_directories(h2r_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_analysis PUBLIC nlohmann_json::nlohmann_json
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(h2r_analysis SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
