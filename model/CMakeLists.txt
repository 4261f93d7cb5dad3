# h2r_model: the H2R-AT neural model (tokenizer, LSTM, CNN region features, stacked attention,
# training, checkpoints, dataset format). Shared by the encoder, the fusion service and `h2r`.
add_library(h2r_model
  layers.cpp
  network.cpp
  tokenizer.cpp
  dataset.cpp
  synthetic.cpp
  checkpoint.cpp
  model.cpp
  train.cpp
)
target_include_directories(h2r_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_model PUBLIC Eigen3::Eigen Threads::Threads h2r_messages
                                PRIVATE nlohmann_json::nlohmann_json)

# h2r-model: synthetic data, training and evaluation from the command line (developer tool).
add_executable(h2r-model tool_main.cpp)
target_link_libraries(h2r-model PRIVATE h2r_model CLI11::CLI11)
