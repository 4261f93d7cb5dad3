# The simulated person, as a library: the reminder generator (reminders), the participant's
# trust (trust_model), the panel that watches, notices and alerts (simulated_panel: reaction
# time, focus cells) and the task briefing a participant reads (briefing). Used by
# h2r-instructor, `h2r dataset`, the bag-of-words encoder, the console and tests; the plan of a
# study with people at the console (console_plan), shared by `h2r study --console` and h2r-console.
add_library(h2r_participant reminders.cpp trust_model.cpp simulated_panel.cpp briefing.cpp
                            console_plan.cpp)
target_include_directories(h2r_participant PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(h2r_participant PUBLIC h2r_messages h2r_sim h2r_camera Eigen3::Eigen
                                             nlohmann_json::nlohmann_json)
