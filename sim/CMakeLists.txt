# The ODE world, the arm, scenarios, mistakes, corrections, outcome judging, assets, and the
# renderer library (sim/render).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
  add_subdirectory(render)
endif()
