# h2r-instructor: the human side.
# h2r_instructor_core: the reminder generator and the participants' trust (also used by
# `h2r dataset`); h2r_instructor: noticing, alerting and focus regions; the process.
add_library(h2r_instructor_core reminders.cpp participant_trust.cpp)
target_include_directories(h2r_instructor_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_instructor_core PUBLIC h2r_messages Eigen3::Eigen
                                                 nlohmann_json::nlohmann_json)

add_library(h2r_instructor instructor.cpp)
target_include_directories(h2r_instructor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_instructor PUBLIC h2r_instructor_core h2r_sim h2r_camera)

add_executable(h2r-instructor main.cpp)
target_link_libraries(h2r-instructor PRIVATE h2r_instructor h2r_bus)
