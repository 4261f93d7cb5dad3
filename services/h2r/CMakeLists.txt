# Boost.Beast (header-only, Debian libboost-dev) for `h2r bridge`, in foxglove_bridge.cpp alone.
find_package(Boost 1.74 REQUIRED)

# h2r: the front end (study, launch, recordings tools, model tools, trust statistics).
add_library(h2r_front score.cpp supervisor.cpp study.cpp study_robust.cpp console_study.cpp launch.cpp
            dataset.cpp diff.cpp recordings.cpp sheets.cpp foxglove_bridge.cpp secure_env.cpp)
target_include_directories(h2r_front PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(h2r_front PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(h2r_front PUBLIC h2r_bus h2r_analysis h2r_model h2r_participant h2r_render
                                        h2r_recording_tools h2r_mcap h2r_render_offline
                                        h2r_foxglove h2r_durable_file
                                        nlohmann_json::nlohmann_json
                                 PRIVATE Boost::headers)

add_executable(h2r main.cpp)
target_compile_definitions(h2r PRIVATE H2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(h2r PRIVATE h2r_front)
