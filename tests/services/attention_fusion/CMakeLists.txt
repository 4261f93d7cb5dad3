h2r_add_test(fusion_core_test SOURCES fusion_core_test.cpp
             LIBS h2r_encoder_core h2r_fusion_core h2r_model)
