# The vocabulary both processes share: genes, scenario, objects, results, messages. No ODE, no ZeroMQ.
file(GLOB GRIPFARM_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM GRIPFARM_COMMON_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/curve_keys.cpp)
add_library(gripfarm_common STATIC ${GRIPFARM_COMMON_SOURCES})
target_include_directories(gripfarm_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gripfarm_common
  PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE gripfarm_warnings)
if(GRIPFARM_PCH)
  target_precompile_headers(gripfarm_common PRIVATE ${GRIPFARM_PCH_HEADERS})  # reused by the others
endif()

# Build info (common/build_info.hpp): a header regenerated at every build by
# cmake/build_info.cmake (git commit, dirty flag, physics id); it changes only when a value does.
# The physics id covers every source that decides an evaluation's result, and the toolchain.
file(GLOB GRIPFARM_PHYSICS_FILES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/common/*.cpp ${PROJECT_SOURCE_DIR}/common/*.hpp
  ${PROJECT_SOURCE_DIR}/worker/*.cpp ${PROJECT_SOURCE_DIR}/worker/*.hpp
  ${PROJECT_SOURCE_DIR}/worker/phases/*.cpp ${PROJECT_SOURCE_DIR}/worker/phases/*.hpp
  ${PROJECT_SOURCE_DIR}/worker/service/eval_child.*)
list(FILTER GRIPFARM_PHYSICS_FILES EXCLUDE REGEX "/common/(protocol[a-z_]*|build_info)\\.")
string(REPLACE ";" "|" GRIPFARM_PHYSICS_LIST "${GRIPFARM_PHYSICS_FILES}")
string(TOUPPER "${CMAKE_BUILD_TYPE}" GRIPFARM_BUILD_TYPE_UPPER)
set(GRIPFARM_TOOLCHAIN "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} | ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${GRIPFARM_BUILD_TYPE_UPPER}} | ode ${ODE_VERSION} | eigen ${Eigen3_VERSION}")
set(GRIPFARM_BUILD_INFO_DIR ${PROJECT_BINARY_DIR}/generated)
add_custom_target(gripfarm_build_info_header
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUTPUT=${GRIPFARM_BUILD_INFO_DIR}/gripfarm_build_info_values.hpp
          -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
          -DTOOLCHAIN=${GRIPFARM_TOOLCHAIN} -DPHYSICS_FILES=${GRIPFARM_PHYSICS_LIST}
          -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${GRIPFARM_BUILD_INFO_DIR}/gripfarm_build_info_values.hpp
  COMMENT "Build info (git commit, physics id)"
  VERBATIM)
add_dependencies(gripfarm_common gripfarm_build_info_header)
target_include_directories(gripfarm_common PRIVATE ${GRIPFARM_BUILD_INFO_DIR})
# CURVE key files, allow-lists and socket security (docs/security.md): both ends, links ZeroMQ.
add_library(gripfarm_curve STATIC ${CMAKE_CURRENT_SOURCE_DIR}/curve_keys.cpp)
target_link_libraries(gripfarm_curve PUBLIC gripfarm_common cppzmq PRIVATE gripfarm_warnings)
gripfarm_reuse_pch(gripfarm_curve)
