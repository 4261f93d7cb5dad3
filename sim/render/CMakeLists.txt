# The renderer library: cameras and projection (no GL), headless EGL/OpenGL rendering, and the
# offline snapshot/benchmark functions that drive the simulator in-process.

# h2r_camera: pinhole cameras, projection of points and boxes. No OpenGL.
add_library(h2r_camera camera.cpp)
target_include_directories(h2r_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_camera PUBLIC h2r_messages Eigen3::Eigen)

# h2r_render: EGL context, assimp meshes, shaded colour + label frames, image encoding.
add_library(h2r_render egl_context.cpp mesh.cpp renderer.cpp image_io.cpp)
target_include_directories(h2r_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_render
  PUBLIC h2r_camera h2r_messages OpenGL::EGL
  PRIVATE OpenGL::OpenGL assimp::assimp opencv_core opencv_imgproc opencv_imgcodecs)

# h2r_render_offline: snapshot and benchmark, running the simulator in-process. Only where the
# simulator library is defined (sim/CMakeLists.txt defines h2r_sim before adding this folder).
if(TARGET h2r_sim)
  add_library(h2r_render_offline offline.cpp)
  target_include_directories(h2r_render_offline PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(h2r_render_offline
    PUBLIC h2r_render h2r_messages
    PRIVATE h2r_sim nlohmann_json::nlohmann_json)
else()
  message(STATUS "h2r_render_offline skipped: no h2r_sim target yet")
endif()
