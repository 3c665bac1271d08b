# The Lab in a real browser (label `browser`): headless Chromium through
# selenium against a real scoe-server, learner and evaluator of this build.
# Exit code 77 (SKIPPED) when chromium, chromium-driver or python3-selenium is
# missing (scripts/install-deps.sh installs them). Screenshots go to
# ${CMAKE_BINARY_DIR}/browser/.
add_test(NAME browser.lab
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/lab_test.py ${CMAKE_BINARY_DIR})
set_tests_properties(browser.lab PROPERTIES LABELS browser TIMEOUT 480
  SKIP_RETURN_CODE 77)
