# h2r-instructor: the human side. Core library (no DDS) + main.cpp.
# Sources are added as their parts land (reminder generator, participant trust, noticing).
set(_instructor_sources)
foreach(f reminders.cpp participant_trust.cpp instructor_core.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    list(APPEND _instructor_sources ${f})
  endif()
endforeach()
if(_instructor_sources)
  add_library(h2r_instructor_core ${_instructor_sources})
  target_include_directories(h2r_instructor_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                        ${PROJECT_SOURCE_DIR})
  target_link_libraries(h2r_instructor_core PUBLIC h2r_messages Eigen3::Eigen)
endif()
