h2r_add_test(trust_stats_test SOURCES trust_stats_test.cpp
             LIBS h2r_trust nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
h2r_add_test(tracker_test SOURCES tracker_test.cpp LIBS h2r_trust)
