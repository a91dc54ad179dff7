# One test executable per source folder; labels: unit (seconds) and integration (real processes).
find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(fuzz)  # the fuzz harnesses; here they replay their corpus as tests

# The suites' precompiled header (GRIPFARM_PCH): the project's one plus gtest, built once in
# gripfarm_test_pch with the suites' common flags and reused by each suite.
if(GRIPFARM_PCH)
  add_library(gripfarm_test_pch OBJECT pch.cpp)
  target_link_libraries(gripfarm_test_pch PRIVATE gripfarm_common GTest::gtest gripfarm_warnings)
  target_compile_definitions(gripfarm_test_pch PRIVATE GRIPFARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_precompile_headers(gripfarm_test_pch PRIVATE ${GRIPFARM_PCH_HEADERS} <filesystem> <gtest/gtest.h>)
endif()

# Every suite's temporary folders (TempDir, ScratchDir, testing::TempDir(), ...) go under one
# folder of the build directory (TMPDIR for the standard library, TEST_TMPDIR for gtest), which a ctest fixture empties before the run and removes after it: a test
# killed by its timeout cannot run its own clean-up, the fixture's still runs.
set(GRIPFARM_TEST_TMPDIR ${CMAKE_BINARY_DIR}/test-tmp)
add_test(NAME test_tmpdir.setup
         COMMAND ${CMAKE_COMMAND} -DDIR=${GRIPFARM_TEST_TMPDIR} -DMODE=setup
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/scratch_tmpdir.cmake)
add_test(NAME test_tmpdir.cleanup
         COMMAND ${CMAKE_COMMAND} -DDIR=${GRIPFARM_TEST_TMPDIR} -DMODE=cleanup
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/scratch_tmpdir.cmake)
set_tests_properties(test_tmpdir.setup PROPERTIES FIXTURES_SETUP gripfarm_tmpdir LABELS "unit;integration")
set_tests_properties(test_tmpdir.cleanup PROPERTIES FIXTURES_CLEANUP gripfarm_tmpdir LABELS "unit;integration")

function(gripfarm_test_suite name dir label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main gripfarm_warnings)
  target_compile_definitions(${name} PRIVATE GRIPFARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(GRIPFARM_PCH)
    target_precompile_headers(${name} REUSE_FROM gripfarm_test_pch)
  endif()
  if(label STREQUAL "integration")
    # Integration suites start the `gripfarm` binary (GRIPFARM_BINARY), so they wait for it to be
    # linked; unit suites are in-process and build in parallel with the CLI.
    target_compile_definitions(${name} PRIVATE GRIPFARM_BINARY="$<TARGET_FILE:gripfarm>")
    add_dependencies(${name} gripfarm)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${label}
                                  ENVIRONMENT TMPDIR=${GRIPFARM_TEST_TMPDIR}
                                  ENVIRONMENT_MODIFICATION TEST_TMPDIR=set:${GRIPFARM_TEST_TMPDIR}
                                  FIXTURES_REQUIRED gripfarm_tmpdir)
endfunction()

gripfarm_test_suite(common_tests common unit gripfarm_common)
gripfarm_test_suite(worker_tests worker unit gripfarm_sim)
gripfarm_test_suite(optimizer_tests coordinator unit gripfarm_ga)
gripfarm_test_suite(cli_tests cli integration nlohmann_json::nlohmann_json)
if(TARGET gripfarm_coordinator AND TARGET gripfarm_worker)
  gripfarm_test_suite(farm_tests farm integration gripfarm_coordinator gripfarm_worker)
endif()
add_subdirectory(python_worker)
target_link_libraries(cli_tests PRIVATE gripfarm_common)  # the scenario ranges, for sweeping them through the CLI
target_sources(cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/cli/heap_reserve.cpp)  # in-process, no gripfarm binary
if(TARGET gripfarm_coordinator AND TARGET gripfarm_worker)
  gripfarm_test_suite(membership_tests membership integration gripfarm_coordinator gripfarm_worker)
  target_compile_definitions(membership_tests PRIVATE GRIPFARM_CMAKE_COMMAND="${CMAKE_COMMAND}")
endif()
gripfarm_test_suite(deploy_tests deploy integration gripfarm_coordinator)  # run-dir figures, --endpoint-file (the journal reader: genes in Z85)
target_include_directories(deploy_tests PRIVATE ${PROJECT_SOURCE_DIR})
add_subdirectory(deploy)  # the SLURM, systemd and install scripts, tested for real
gripfarm_test_suite(report_tests report integration gripfarm_report)  # the run report, drawing and build sheet
if(TARGET gripfarm_coordinator)
  gripfarm_test_suite(progress_unit_tests progress/unit unit gripfarm_coordinator)
  # The job table and the dispatcher, with no socket and a clock the test sets.
  gripfarm_test_suite(broker_unit_tests broker/unit unit gripfarm_coordinator)
endif()
if(TARGET gripfarm_coordinator)
  gripfarm_test_suite(progress_tests progress integration nlohmann_json::nlohmann_json)
endif()
if(TARGET gripfarm_coordinator AND TARGET gripfarm_worker)
  gripfarm_test_suite(robustness_unit_tests robustness/unit unit gripfarm_coordinator)
  gripfarm_test_suite(robustness_tests robustness integration gripfarm_coordinator gripfarm_sim)
endif()
if(TARGET gripfarm_coordinator AND TARGET gripfarm_worker)
  # CURVE, ZAP and the plausibility rule (docs/security.md); the multi-host and forging runs.
  gripfarm_test_suite(security_tests security integration gripfarm_coordinator gripfarm_worker)
  add_subdirectory(security)
endif()
