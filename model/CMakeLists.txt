# h2r_model: the H2R-AT neural model (tokenizer, LSTM, CNN region features, stacked attention,
# training, checkpoints, dataset format). Shared by the encoder, the fusion service and `h2r`.
add_library(h2r_model
  layers.cpp
  network.cpp
)
target_include_directories(h2r_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_model PUBLIC Eigen3::Eigen Threads::Threads h2r_messages
                                PRIVATE nlohmann_json::nlohmann_json)
