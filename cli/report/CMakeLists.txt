# The run report (gripfarm report, run --report-every, eval --svg): HTML + SVG, build sheet.
file(GLOB GRIPFARM_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gripfarm_report STATIC ${GRIPFARM_REPORT_SOURCES})
target_link_libraries(gripfarm_report PUBLIC gripfarm_sim gripfarm_coordinator
  PRIVATE gripfarm_warnings)
# The build a report names (report_build_version()): the git commit at configure time.
find_package(Git QUIET)
set(GRIPFARM_GIT_COMMIT "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _commit
    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _git_result)
  if(_git_result EQUAL 0 AND _commit)
    set(GRIPFARM_GIT_COMMIT "${PROJECT_VERSION} (git ${_commit})")
  endif()
endif()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/report.cpp PROPERTIES
  COMPILE_DEFINITIONS "GRIPFARM_GIT_COMMIT=\"${GRIPFARM_GIT_COMMIT}\"")
