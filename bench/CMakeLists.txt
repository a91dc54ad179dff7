# Benchmarks print figures; they are never part of the test suite. Each bench/*.cpp is one program.
file(GLOB GRIPFARM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source ${GRIPFARM_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE gripfarm_sim gripfarm_ga gripfarm_warnings)
  gripfarm_reuse_pch(${name})
  target_compile_definitions(${name} PRIVATE GRIPFARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GRIPFARM_BINARY="$<TARGET_FILE:gripfarm>")
endforeach()

# --- optimizer_bench, cmaes_bench: pagmo2 beside our optimisers when libpagmo-dev is installed -------
find_package(Pagmo QUIET)
foreach(bench optimizer_bench cmaes_bench)
  if(Pagmo_FOUND AND TARGET ${bench})
    target_link_libraries(${bench} PRIVATE Pagmo::pagmo)
    target_compile_definitions(${bench} PRIVATE GRIPFARM_HAVE_PAGMO)
  endif()
endforeach()
# --- end optimizer_bench -----------------------------------------------------------------------
if(TARGET report_bench)
  target_link_libraries(report_bench PRIVATE gripfarm_report)  # the run report (docs/report.md)
endif()
if(TARGET coordinator_ceiling_bench)
  target_link_libraries(coordinator_ceiling_bench PRIVATE gripfarm_coordinator)  # cppzmq: fake workers
endif()
foreach(bench farm_parallel_efficiency_bench farm_many_workers_bench)  # the journal reader
  if(TARGET ${bench})
    target_link_libraries(${bench} PRIVATE gripfarm_coordinator)
  endif()
endforeach()
