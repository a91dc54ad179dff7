# One test executable per source folder; labels: unit (seconds) and integration (real processes).
find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(fuzz)  # the fuzz harnesses; here they replay their corpus as tests

function(gripfarm_test_suite name dir label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main gripfarm_warnings)
  target_compile_definitions(${name} PRIVATE
    GRIPFARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GRIPFARM_BINARY="$<TARGET_FILE:gripfarm>")
  add_dependencies(${name} gripfarm)
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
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
if(TARGET gripfarm_coordinator AND TARGET gripfarm_worker)
  # CURVE, ZAP and the plausibility rule (docs/security.md); the multi-host and forging runs.
  gripfarm_test_suite(security_tests security integration gripfarm_coordinator gripfarm_worker)
  add_subdirectory(security)
endif()
