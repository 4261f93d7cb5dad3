# h2r-instructor: the human side. Core library (no DDS) + main.cpp.
# Sources are added as their parts land (reminder generator, participant trust, noticing).
set(_instructor_sources)
foreach(f reminders.cpp participant_trust.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    list(APPEND _instructor_sources ${f})
  endif()
endforeach()
if(_instructor_sources)
  add_library(h2r_instructor_core ${_instructor_sources})
  target_include_directories(h2r_instructor_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                        ${PROJECT_SOURCE_DIR})
  target_link_libraries(h2r_instructor_core PUBLIC h2r_messages Eigen3::Eigen nlohmann_json::nlohmann_json)
endif()

# The panel's core (noticing, alerting, focus regions) and the process.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/participant_trust.cpp)
  add_library(h2r_instructor instructor.cpp)
  target_include_directories(h2r_instructor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(h2r_instructor PUBLIC h2r_instructor_core h2r_sim h2r_camera)

  add_executable(h2r-instructor main.cpp)
  target_link_libraries(h2r-instructor PRIVATE h2r_instructor h2r_bus)
endif()
