# The ctest fixture of the suites' temporary folder (docs/testing.md, "Clean-up"): `setup` empties
# and creates it before the first test, `cleanup` removes it after the last, so what a test
# killed by its timeout left behind goes with the run.
#   cmake -DDIR=<folder> -DMODE=setup|cleanup -P scratch_tmpdir.cmake
if(NOT DIR)
  message(FATAL_ERROR "scratch_tmpdir.cmake: DIR is not set")
endif()
file(REMOVE_RECURSE "${DIR}")
if(MODE STREQUAL "setup")
  file(MAKE_DIRECTORY "${DIR}")
endif()
