# One folder per process: a core library (pure logic, no DDS) and a short main.cpp.
foreach(dir simulator renderer instructor console language_encoder attention_fusion corrector
            trust_tracker recorder h2r)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
