# Writes IN as a C string constant NAME (default kH2rIdlText) into OUT.
if(NOT DEFINED NAME OR NAME STREQUAL "")
  set(NAME kH2rIdlText)
endif()
file(READ ${IN} text HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${text}")
file(WRITE ${OUT} "const char ${NAME}[] = {${bytes} 0x00};\n")
