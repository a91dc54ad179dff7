# gripfarm_sim: the ODE physics (worker/*.cpp, the simulation's phases in worker/phases/*.cpp).
# gripfarm_worker: the process that serves jobs (worker/service/*.cpp), the only part of the
# worker that links ZeroMQ.
file(GLOB GRIPFARM_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/phases/*.cpp)
add_library(gripfarm_sim STATIC ${GRIPFARM_SIM_SOURCES})
target_link_libraries(gripfarm_sim PUBLIC gripfarm_common PRIVATE PkgConfig::ODE gripfarm_warnings)
gripfarm_reuse_pch(gripfarm_sim)

file(GLOB GRIPFARM_WORKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/service/*.cpp)
if(GRIPFARM_WORKER_SOURCES)
  add_library(gripfarm_worker STATIC ${GRIPFARM_WORKER_SOURCES})
  target_link_libraries(gripfarm_worker PUBLIC gripfarm_sim gripfarm_curve cppzmq PRIVATE gripfarm_warnings)
  gripfarm_reuse_pch(gripfarm_worker)
endif()
