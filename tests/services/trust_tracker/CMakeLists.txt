h2r_add_test(tracker_test SOURCES tracker_test.cpp LIBS h2r_trust)
