# Tests of foxglove/: the views of the h2r topics, and the IDL against Foxglove's own schemas.
h2r_add_test(test_foxglove_views SOURCES test_views.cpp
  LIBS h2r_foxglove h2r_mcap h2r_bus nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
h2r_add_test(test_bridge_core SOURCES test_bridge_core.cpp
  LIBS h2r_foxglove nlohmann_json::nlohmann_json)

# `h2r bridge` with Foxglove's own client (tests/foxglove/js, npm ci there), the recorder beside
# it: real processes on a private DDS domain in the recorder tests' band (201-230).
h2r_add_test(bridge_test SOURCES bridge_test.cpp
  LIBS h2r_bus h2r_mcap nlohmann_json::nlohmann_json)
set_tests_properties(bridge_test PROPERTIES LABELS integration TIMEOUT 180)
