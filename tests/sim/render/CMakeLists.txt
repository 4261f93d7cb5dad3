h2r_add_test(render_camera_test SOURCES camera_test.cpp LIBS h2r_camera)
h2r_add_test(render_renderer_test SOURCES renderer_test.cpp
  LIBS h2r_render opencv_core opencv_imgcodecs)
if(TARGET h2r_render_offline)
  h2r_add_test(render_offline_test SOURCES offline_test.cpp
    LIBS h2r_render_offline h2r_sim opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)
endif()
