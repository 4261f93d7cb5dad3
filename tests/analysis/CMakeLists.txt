h2r_add_test(trust_stats_test SOURCES trust_stats_test.cpp
             LIBS h2r_analysis nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
