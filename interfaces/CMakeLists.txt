# The contract between processes: IDL types (idlc), their plain C++ mirrors, and the bus.

# h2r_messages: plain C++ message structs and enum names; no DDS. Every core links this.
add_library(h2r_messages messages.cpp)
target_include_directories(h2r_messages PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# h2r_idl: the idlc-generated C types and topic descriptors.
idlc_generate(TARGET h2r_idl FILES h2r.idl WARNINGS no-implicit-extensibility)
