# The contract between processes: IDL types (idlc), their plain C++ mirrors, and the bus.

# h2r_messages: plain C++ message structs and enum names; no DDS. Every core links this.
add_library(h2r_messages messages.cpp)
target_include_directories(h2r_messages PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# h2r_idl: the idlc-generated C types and topic descriptors.
idlc_generate(TARGET h2r_idl FILES h2r.idl WARNINGS no-implicit-extensibility)

# The IDL text, compiled in: recordings carry it as their schema.
set(_idl_c ${CMAKE_CURRENT_BINARY_DIR}/h2r_idl_text.c)
add_custom_command(
  OUTPUT ${_idl_c}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/h2r.idl -DOUT=${_idl_c}
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS h2r.idl ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake)

# Version string every service reports and every recording carries: the commit being built,
# looked up at every build.
set(_version_c ${CMAKE_CURRENT_BINARY_DIR}/h2r_version.c)
add_custom_target(h2r_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${_version_c}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/GitVersion.cmake
  BYPRODUCTS ${_version_c}
  COMMENT "")

# h2r_bus: the bus seam, its Cyclone and in-memory implementations, the service edge.
add_library(h2r_bus
  bus/topics.cpp bus/cyclone_bus.cpp bus/memory_bus.cpp bus/service_host.cpp bus/cli.cpp
  bus/security.cpp ${_idl_c}
  ${_version_c})
add_dependencies(h2r_bus h2r_version)
target_include_directories(h2r_bus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(h2r_bus PUBLIC h2r_messages CycloneDDS::ddsc Threads::Threads
                              CLI11::CLI11 yaml-cpp PRIVATE h2r_idl)
