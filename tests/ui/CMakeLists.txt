# The browser UI in Debian's Chromium, driven by playwright-core (from web-static's lock file).
# `./cranio setup` builds web-static/dist before the tests run.
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME ui_e2e
    COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ui_test.mjs $<TARGET_FILE:craniod>
            ${CRANIO_PLUGIN_OUTPUT_DIR} ${PROJECT_SOURCE_DIR}/web-static/dist
            ${CMAKE_CURRENT_BINARY_DIR}/artefacts ${PROJECT_SOURCE_DIR}/web-static/package.json
            $<TARGET_FILE:cranio-camera> ${CRANIO_SHARED_DATA})
  set_tests_properties(ui_e2e PROPERTIES TIMEOUT 600)
endif()
