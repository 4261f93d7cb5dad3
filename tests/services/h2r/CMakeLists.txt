h2r_add_test(dataset_test SOURCES dataset_test.cpp LIBS h2r_model)
h2r_add_test(score_test SOURCES score_test.cpp LIBS h2r_front)
h2r_add_test(supervisor_test SOURCES supervisor_test.cpp LIBS h2r_front)
h2r_add_test(replay_schedule_test SOURCES replay_schedule_test.cpp LIBS h2r_front)
