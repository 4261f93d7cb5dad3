# The ODE world, the arm, scenarios, mistakes, corrections, outcome judging, assets, and the
# renderer library (sim/render).

# h2r_sim: layouts, the JACO arm in ODE, episodes with mistakes and corrections, outcomes.
add_library(h2r_sim
  assets.cpp
  catalog.cpp
  episode.cpp
  kinematics.cpp
  offline.cpp
  scenario.cpp
  trajectory.cpp
  world.cpp)
target_include_directories(h2r_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_sim PUBLIC h2r_messages Eigen3::Eigen PRIVATE PkgConfig::ODE)
target_compile_definitions(h2r_sim PRIVATE
  H2R_SIM_ASSET_DIR="${PROJECT_SOURCE_DIR}/sim/assets")

# h2r-make-meshes: writes sim/assets/meshes/*.obj + .mtl from the catalog (output committed).
add_executable(h2r-make-meshes assets/make_meshes.cpp)
target_link_libraries(h2r-make-meshes PRIVATE h2r_sim)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
  add_subdirectory(render)
endif()
