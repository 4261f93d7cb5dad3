h2r_add_test(model_layers_test SOURCES layers_test.cpp LIBS h2r_model)
h2r_add_test(model_network_test SOURCES network_test.cpp LIBS h2r_model)
h2r_add_test(model_tokenizer_test SOURCES tokenizer_test.cpp LIBS h2r_model)
h2r_add_test(model_test SOURCES model_test.cpp LIBS h2r_model)
