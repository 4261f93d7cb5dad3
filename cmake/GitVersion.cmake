# Writes OUT, a C file defining kH2rVersion = "VERSION+<commit>[-dirty]", and rewrites it only
# when that string changes (so a build at an unchanged commit recompiles nothing). Run at every
# build (interfaces/CMakeLists.txt), so the version every service reports and every recording
# carries is the commit the binaries were built from, not the one CMake was configured at.
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${SRC}
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT commit)
  set(commit "nogit")
else()
  # Tracked files changed since that commit: say so.
  execute_process(COMMAND git diff --quiet HEAD -- WORKING_DIRECTORY ${SRC}
                  RESULT_VARIABLE dirty ERROR_QUIET)
  if(NOT dirty EQUAL 0)
    string(APPEND commit "-dirty")
  endif()
endif()
set(text "const char kH2rVersion[] = \"${VERSION}+${commit}\";\n")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT "${old}" STREQUAL "${text}")
  file(WRITE ${OUT} "${text}")
endif()
