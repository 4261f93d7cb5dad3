h2r_add_test(model_layers_test SOURCES layers_test.cpp LIBS h2r_model)
h2r_add_test(model_network_test SOURCES network_test.cpp LIBS h2r_model)
h2r_add_test(model_tokenizer_test SOURCES tokenizer_test.cpp LIBS h2r_model)
h2r_add_test(model_test SOURCES model_test.cpp LIBS h2r_model nlohmann_json::nlohmann_json)
h2r_add_test(default_model_test SOURCES default_model_test.cpp LIBS nlohmann_json::nlohmann_json)
h2r_add_test(model_word_vectors_test SOURCES word_vectors_test.cpp
             LIBS h2r_model h2r_participant h2r_sim)
target_compile_definitions(model_word_vectors_test PRIVATE
  H2R_WORD_VECTORS_FILE="${H2R_WORD_VECTORS_FILE}")
if(TARGET h2r_word_vectors_file)
  add_dependencies(model_word_vectors_test h2r_word_vectors_file)
endif()
