# Integration tests: real processes on loopback, each run on a DDS domain of its own.
h2r_add_test(study_test SOURCES study_test.cpp LIBS nlohmann_json::nlohmann_json)
set_tests_properties(study_test PROPERTIES LABELS integration TIMEOUT 900)
# Fault injection: kill -9 of each service in turn, a stall, kill -9 of the study and --resume, a
# full disk. Four studies of 16 episodes (and two resumes) one after another.
h2r_add_test(robust_test SOURCES robust_test.cpp LIBS nlohmann_json::nlohmann_json h2r_mcap)
set_tests_properties(robust_test PROPERTIES LABELS integration TIMEOUT 2400)

# DDS Security: a secure study with intruders on its domain, and bad credentials. The intruder
# is a small program of the project's IDL types that tries to command the arm.
add_executable(intruder intruder.cpp)
target_link_libraries(intruder PRIVATE h2r_bus nlohmann_json::nlohmann_json)
set_target_properties(intruder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
h2r_add_test(secure_study_test SOURCES secure_study_test.cpp LIBS h2r_bus nlohmann_json::nlohmann_json)
add_dependencies(secure_study_test intruder)
set_tests_properties(secure_study_test PROPERTIES LABELS integration TIMEOUT 900)
