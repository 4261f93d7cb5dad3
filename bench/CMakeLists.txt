# Benchmarks: separate programs that print figures (never tests). One subfolder per area.
foreach(dir sim render model recorder latency study)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
