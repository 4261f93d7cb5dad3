h2r_add_test(model_layers_test SOURCES layers_test.cpp LIBS h2r_model)
