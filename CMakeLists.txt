cmake_minimum_required(VERSION 3.25)
project(GripFarm VERSION 0.1.0 LANGUAGES CXX)

# GripFarm: evolves passive hot-melt-adhesive grippers with a GA whose candidates are scored
# by an ODE simulation. Dependency direction: common <- worker, common <- coordinator, cli uses all.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GRIPFARM_BUILD_TESTS "Build the test suite" ON)
option(GRIPFARM_BUILD_BENCH "Build the benchmarks" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(cppzmq REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

# One interface target carries the warning flags for every project target.
add_library(gripfarm_warnings INTERFACE)
target_compile_options(gripfarm_warnings INTERFACE -Wall -Wextra -Wpedantic)

add_subdirectory(common)
add_subdirectory(worker)
add_subdirectory(coordinator)
add_subdirectory(cli)

if(GRIPFARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRIPFARM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
