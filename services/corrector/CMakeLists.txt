add_library(h2r_corrector_core corrector_core.cpp grounding.cpp)
target_include_directories(h2r_corrector_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_corrector_core PUBLIC h2r_messages PRIVATE h2r_bus h2r_model h2r_camera)

add_executable(h2r-corrector main.cpp)
target_link_libraries(h2r-corrector PRIVATE h2r_corrector_core h2r_bus)
