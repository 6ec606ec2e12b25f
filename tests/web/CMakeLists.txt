# Browser test of `quadmotion serve` (node's test runner; playwright-core and
# Debian's Chromium). They need the bundled viewer and npm's packages from web/package-lock.json
# (the `viewer` target). Without Chromium they fail with a message that says how to install it.
if(NOT QUADMOTION_BUILD_VIEWER)
  return()
endif()
find_program(QUADMOTION_NODE node REQUIRED)
set(web_env
  QUADMOTION_CLI=$<TARGET_FILE:quadmotion_cli>
  QUADMOTION_WEB=${CMAKE_SOURCE_DIR}/web
  QUADMOTION_SHARED_DATA=${QUADMOTION_SHARED_DATA}
  QUADMOTION_TEST_OUT=${CMAKE_BINARY_DIR}/web-test-output)
add_test(NAME web.viewer COMMAND ${QUADMOTION_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/viewer.test.mjs)
set_tests_properties(web.viewer PROPERTIES ENVIRONMENT "${web_env}" TIMEOUT 600)
