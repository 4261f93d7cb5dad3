h2r_add_test(render_camera_test SOURCES camera_test.cpp LIBS h2r_camera)
h2r_add_test(render_renderer_test SOURCES renderer_test.cpp
  LIBS h2r_render opencv_core opencv_imgcodecs)
