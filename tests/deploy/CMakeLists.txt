# deploy/: launch manifests, multi-host DDS, swapping one service, the namespace test.
h2r_add_test(launch_manifest_test SOURCES launch_manifest_test.cpp LIBS h2r_front)
h2r_add_test(bow_encoder_test SOURCES bow_encoder_test.cpp LIBS h2r_encoder_core)
h2r_add_test(compare_test SOURCES compare_test.cpp LIBS h2r_front)
# Real processes: the encoder swapped mid-study, and an offline A/B of two encoders.
h2r_add_test(swap_test SOURCES swap_test.cpp LIBS nlohmann_json::nlohmann_json)
set_tests_properties(swap_test PROPERTIES LABELS integration TIMEOUT 900)
# Three hosts in network namespaces (root only; skipped with the reason otherwise).
h2r_add_test(netns_test SOURCES netns_test.cpp LIBS nlohmann_json::nlohmann_json)
set_tests_properties(netns_test PROPERTIES LABELS integration TIMEOUT 900)
