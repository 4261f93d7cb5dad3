add_library(h2r_fusion_core fusion_core.cpp)
target_include_directories(h2r_fusion_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_fusion_core PUBLIC h2r_model h2r_messages)

add_executable(h2r-attention-fusion main.cpp)
target_compile_definitions(h2r-attention-fusion PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(h2r-attention-fusion PRIVATE h2r_fusion_core h2r_bus)
