# The vocabulary both processes share: genes, scenario, objects, results, messages. No ODE, no ZeroMQ.
file(GLOB GRIPFARM_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gripfarm_common STATIC ${GRIPFARM_COMMON_SOURCES})
target_include_directories(gripfarm_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gripfarm_common
  PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE gripfarm_warnings)
