h2r_add_test(bus_test SOURCES bus_test.cpp LIBS h2r_bus)
set_tests_properties(bus_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml")
