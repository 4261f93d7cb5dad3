# h2r-console: real participants in a browser (console_core: the pure logic; web_server: the
# only Boost.Beast translation unit; page/: the participant's and the researcher's pages,
# compiled into the binary).
find_package(Boost 1.74 REQUIRED)

add_library(h2r_console_core console_core.cpp)
target_include_directories(h2r_console_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_console_core PUBLIC h2r_messages h2r_sim h2r_participant
                                              nlohmann_json::nlohmann_json
                                       PRIVATE h2r_camera h2r_analysis)

add_library(h2r_console_web web_server.cpp)
target_include_directories(h2r_console_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_console_web PRIVATE Boost::headers Threads::Threads)

set(_pages)
foreach(page participant monitor)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/page_${page}.c)
  if(page STREQUAL "participant")
    set(_name kConsolePage)
  else()
    set(_name kMonitorPage)
  endif()
  add_custom_command(
    OUTPUT ${_out}
    COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/page/${page}.html -DOUT=${_out}
            -DNAME=${_name} -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
    DEPENDS page/${page}.html ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake)
  list(APPEND _pages ${_out})
endforeach()

add_executable(h2r-console main.cpp ${_pages})
target_link_libraries(h2r-console PRIVATE h2r_console_core h2r_console_web h2r_bus
                                          opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(h2r-console SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
