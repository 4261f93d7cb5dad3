# Integration tests: real processes on loopback, each run on a DDS domain of its own.
h2r_add_test(study_test SOURCES study_test.cpp LIBS nlohmann_json::nlohmann_json)
set_tests_properties(study_test PROPERTIES LABELS integration TIMEOUT 900)
