h2r_add_test(correction_path_test SOURCES correction_path_test.cpp
             LIBS h2r_encoder_core h2r_fusion_core h2r_corrector_core h2r_renderer_core h2r_render
                  h2r_sim h2r_model)
h2r_add_test(grounding_test SOURCES grounding_test.cpp LIBS h2r_corrector_core h2r_model)
