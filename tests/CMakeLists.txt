# Tests mirror the source tree: tests/<folder>/ holds the tests of <folder>/.
foreach(dir interfaces sim sim/render model analysis recorder
            participant services/simulator services/renderer services/language_encoder
            services/attention_fusion services/corrector services/trust_tracker services/recorder
            services/h2r integration deploy)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
