add_library(h2r_renderer_core renderer_core.cpp)
target_include_directories(h2r_renderer_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_renderer_core PUBLIC h2r_render h2r_messages)

add_executable(h2r-renderer main.cpp)
target_link_libraries(h2r-renderer PRIVATE h2r_renderer_core h2r_render_offline h2r_sim h2r_bus
                                           nlohmann_json::nlohmann_json)
