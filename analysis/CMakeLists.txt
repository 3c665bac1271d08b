# The analysis package's tests (pytest, Debian's python3-pytest): its
# statistics and loader, and every table of experiments/*/README.md and
# docs/RESULTS.md regenerated from the committed results. /usr/bin/python3
# is the interpreter with Debian's numpy, scipy and matplotlib.
add_test(NAME analysis
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/tests
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(analysis PROPERTIES
                     LABELS analysis
                     ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR};MPLBACKEND=Agg")
