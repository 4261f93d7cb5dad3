# Integration tests: real processes on loopback, each run on a DDS domain of its own.
h2r_add_test(study_test SOURCES study_test.cpp LIBS nlohmann_json::nlohmann_json)
set_tests_properties(study_test PROPERTIES LABELS integration TIMEOUT 900)
# Fault injection: kill -9 of each service in turn, a stall, kill -9 of the study and --resume, a
# full disk. Four studies of 16 episodes (and two resumes) one after another.
h2r_add_test(robust_test SOURCES robust_test.cpp LIBS nlohmann_json::nlohmann_json h2r_mcap)
set_tests_properties(robust_test PROPERTIES LABELS integration TIMEOUT 2400)
# Defence in depth without DDS Security: forgeries, floods and a second study on one domain.
add_executable(h2r-test-intruder intruder.cpp)
target_link_libraries(h2r-test-intruder PRIVATE h2r_bus CLI11::CLI11)
set_target_properties(h2r-test-intruder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
h2r_add_test(defence_test SOURCES defence_test.cpp LIBS nlohmann_json::nlohmann_json h2r_mcap)
add_dependencies(defence_test h2r-test-intruder)
set_tests_properties(defence_test PROPERTIES LABELS integration TIMEOUT 900)
# DDS Security: a secure study with intruders on its domain (one without credentials, one with
# the renderer's identity), and bad credentials. The intruder is built from the project's IDL
# types on Cyclone's C API, so that a refused writer is a result, not an abort.
add_executable(h2r-test-secure-intruder secure_intruder.cpp)
target_link_libraries(h2r-test-secure-intruder PRIVATE h2r_bus nlohmann_json::nlohmann_json)
set_target_properties(h2r-test-secure-intruder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
h2r_add_test(secure_study_test SOURCES secure_study_test.cpp LIBS h2r_bus nlohmann_json::nlohmann_json)
add_dependencies(secure_study_test h2r-test-secure-intruder)
set_tests_properties(secure_study_test PROPERTIES LABELS integration TIMEOUT 900)
