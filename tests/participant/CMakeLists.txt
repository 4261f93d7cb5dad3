h2r_add_test(reminders_test SOURCES reminders_test.cpp LIBS h2r_participant)
h2r_add_test(trust_model_test SOURCES trust_model_test.cpp LIBS h2r_participant)
h2r_add_test(briefing_test SOURCES briefing_test.cpp LIBS h2r_participant)
