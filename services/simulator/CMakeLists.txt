add_library(h2r_simulator_core simulator_core.cpp)
target_include_directories(h2r_simulator_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_simulator_core PUBLIC h2r_sim h2r_messages)

add_executable(h2r-simulator main.cpp)
target_link_libraries(h2r-simulator PRIVATE h2r_simulator_core h2r_bus nlohmann_json::nlohmann_json)
