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
# The benchmarks (bench/, `build/bench/...` in the docs) print figures and are no part of the
# suite: off unless asked for, e.g. `bash deploy/build.sh -DGRIPFARM_BUILD_BENCH=ON`.
option(GRIPFARM_BUILD_BENCH "Build the benchmarks (bench/)" OFF)
# Checking builds (docs/testing.md): each in a build directory of its own.
option(GRIPFARM_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(GRIPFARM_FUZZ "Build the libFuzzer harnesses in tests/fuzz (clang only; implies GRIPFARM_SANITIZE)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(cppzmq REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

if(GRIPFARM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GRIPFARM_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14")
endif()
if(GRIPFARM_SANITIZE OR GRIPFARM_FUZZ)
  # Every target, libraries included, so a bug is caught where it happens; UB aborts at once.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined)
endif()
if(GRIPFARM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage feedback in the code under test
endif()

# One interface target carries the warning flags for every project target.
add_library(gripfarm_warnings INTERFACE)
target_compile_options(gripfarm_warnings INTERFACE -Wall -Wextra -Wpedantic)

# Precompiled headers (docs/testing.md has the figures): nlohmann/json.hpp, which most translation
# units include through the project's headers, and the standard headers most files use. One header
# is built in gripfarm_common and reused by every other library, the CLI, the benchmarks and the
# fuzz harnesses (gripfarm_reuse_pch); the test suites share one that adds gtest
# (tests/CMakeLists.txt). -DGRIPFARM_PCH=OFF builds without, e.g. to check that every file
# includes what it uses.
option(GRIPFARM_PCH "Precompiled headers for nlohmann/json, gtest and the standard library" ON)
set(GRIPFARM_PCH_HEADERS
  <nlohmann/json.hpp> <algorithm> <chrono> <cmath> <fstream> <functional> <map> <memory>
  <optional> <sstream> <stdexcept> <string> <vector>)
function(gripfarm_reuse_pch target)
  if(GRIPFARM_PCH)
    target_precompile_headers(${target} REUSE_FROM gripfarm_common)
  endif()
endfunction()

# ccache, when installed, for every compile: a fresh build directory or a rebuild after switching
# branches takes the unchanged objects from the cache (docs/testing.md). pch_defines,time_macros
# is what ccache needs to cache compiles that use the precompiled headers. -DGRIPFARM_CCACHE=OFF,
# or a CMAKE_CXX_COMPILER_LAUNCHER of one's own, leaves it out.
option(GRIPFARM_CCACHE "Compile through ccache when it is installed" ON)
if(GRIPFARM_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(GRIPFARM_CCACHE_PROGRAM ccache)
  if(GRIPFARM_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros ${GRIPFARM_CCACHE_PROGRAM})
  endif()
endif()

add_subdirectory(common)
add_subdirectory(worker)
add_subdirectory(coordinator)
add_subdirectory(cli)
include(deploy/install.cmake)  # cmake --install: binary, scenarios, units, SLURM script, docs

if(GRIPFARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRIPFARM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
