h2r_add_test(console_core_test SOURCES console_core_test.cpp LIBS h2r_console_core h2r_sim)

# Real browsers (Debian's chromium-headless-shell, driven by puppeteer-core from js/, installed
# by `npm ci` there) against a real `h2r study --console` and a real h2r-console.
h2r_add_test(console_browser_test SOURCES console_browser_test.cpp
             LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(console_browser_test PRIVATE
  H2R_CONSOLE_JS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/js")
set_tests_properties(console_browser_test PROPERTIES LABELS "integration;browser" TIMEOUT 900)
