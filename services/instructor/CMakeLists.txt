# h2r-instructor: the simulated participant panel (participant/) on the bus.
add_executable(h2r-instructor main.cpp)
target_link_libraries(h2r-instructor PRIVATE h2r_participant h2r_bus)
