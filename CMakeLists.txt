cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's VTK config needs MPI's C target (see shared DEPENDENCIES.md).
project(autopilot VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(AUTOPILOT_WERROR "Treat warnings as errors" OFF)
option(AUTOPILOT_BUILD_TESTS "Build the tests" ON)
option(AUTOPILOT_BUILD_BENCHMARKS "Build the benchmarks" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AutopilotCcache)
include(AutopilotHelpers)
include(AutopilotDependencies)
include(AutopilotLcm)
include(AutopilotFuzz)

if(AUTOPILOT_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(src/msgs)
add_subdirectory(src/core)
add_subdirectory(src/telemetry)
add_subdirectory(src/control)
add_subdirectory(src/safety)
add_subdirectory(src/fleet)
add_subdirectory(src/drivers)
add_subdirectory(src/sim)
add_subdirectory(src/estimation)
add_subdirectory(src/mapping)
add_subdirectory(src/planning)
add_subdirectory(src/perception)
add_subdirectory(src/calibration)
# The 360-degree catadioptric camera's unwarp.
add_subdirectory(src/omni)
add_subdirectory(src/config)
add_subdirectory(src/app)
add_subdirectory(tools/render_frames)
# The Mega firmware (avr-gcc) and its host-built core.
add_subdirectory(firmware)

include(AutopilotPackage)

if(AUTOPILOT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(AUTOPILOT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
