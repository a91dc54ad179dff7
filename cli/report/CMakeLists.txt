# The run report (gripfarm report, run --report-every, eval --svg): HTML + SVG, build sheet.
file(GLOB GRIPFARM_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gripfarm_report STATIC ${GRIPFARM_REPORT_SOURCES})
target_link_libraries(gripfarm_report PUBLIC gripfarm_sim gripfarm_coordinator
  PRIVATE gripfarm_warnings)
gripfarm_reuse_pch(gripfarm_report)
