# gripfarm_ga: the optimisers (coordinator/optimizers/*.cpp), testable without ZeroMQ or ODE.
# gripfarm_coordinator: the run record (run/), the broker (broker/) and their wiring (coordinator/*.cpp), links ZeroMQ.
file(GLOB GRIPFARM_GA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/optimizers/*.cpp)
add_library(gripfarm_ga STATIC ${GRIPFARM_GA_SOURCES})
target_link_libraries(gripfarm_ga PUBLIC gripfarm_common PRIVATE gripfarm_warnings)
gripfarm_reuse_pch(gripfarm_ga)

file(GLOB GRIPFARM_COORDINATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/run/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/broker/*.cpp)
if(GRIPFARM_COORDINATOR_SOURCES)
  add_library(gripfarm_coordinator STATIC ${GRIPFARM_COORDINATOR_SOURCES})
  target_link_libraries(gripfarm_coordinator PUBLIC gripfarm_ga gripfarm_curve cppzmq PRIVATE gripfarm_warnings)
  gripfarm_reuse_pch(gripfarm_coordinator)
endif()
