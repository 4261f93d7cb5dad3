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
