# foxglove/: Foxglove views of the h2r topics (pure core) for recordings and the live bridge.

# The foxglove IDL text, compiled in: every foxglove channel carries it as its schema.
set(_foxglove_idl_c ${CMAKE_CURRENT_BINARY_DIR}/foxglove_idl_text.c)
add_custom_command(
  OUTPUT ${_foxglove_idl_c}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/interfaces/foxglove.idl
          -DOUT=${_foxglove_idl_c} -DNAME=kFoxgloveIdlText
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/interfaces/foxglove.idl ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake)

add_library(h2r_foxglove views.cpp bridge.cpp ${_foxglove_idl_c})
target_include_directories(h2r_foxglove PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_foxglove PUBLIC h2r_messages PRIVATE opencv_core opencv_imgproc
                      opencv_imgcodecs nlohmann_json::nlohmann_json)
