# h2r_encoder_core: both encoders (the model's LSTM, and a bag of words fitted to it on the
# reminder generator's sentences); h2r-language-encoder: the process.
add_library(h2r_encoder_core encoder_core.cpp)
target_include_directories(h2r_encoder_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_encoder_core PUBLIC h2r_model h2r_messages
                                       PRIVATE h2r_participant h2r_sim Eigen3::Eigen)

add_executable(h2r-language-encoder main.cpp)
target_compile_definitions(h2r-language-encoder PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(h2r-language-encoder PRIVATE h2r_encoder_core h2r_bus)
