# Tests of sim/ (the renderer's tests live in tests/sim/render).
h2r_add_test(sim_kinematics_test SOURCES kinematics_test.cpp LIBS h2r_sim)
h2r_add_test(sim_world_test SOURCES world_test.cpp LIBS h2r_sim)
h2r_add_test(sim_episode_test SOURCES episode_test.cpp LIBS h2r_sim Threads::Threads)
h2r_add_test(sim_grid_test SOURCES grid_test.cpp LIBS h2r_sim LABELS slow)
