# Writes IN as a C string constant kH2rIdlText into OUT.
file(READ ${IN} text HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${text}")
file(WRITE ${OUT} "const char kH2rIdlText[] = {${bytes} 0x00};\n")
