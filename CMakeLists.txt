cmake_minimum_required(VERSION 3.25)
project(voxcam VERSION 0.1.0 LANGUAGES CXX)

# voxcam: CAM verification — plan on voxels, replay G-code, measure gouge/scallop/stock.
# One library per folder (voxcam_<folder>, alias voxcam::<folder>); flags live in INTERFACE
# targets (cmake/VoxcamWarnings.cmake), never in global variables.

set(VOXCAM_CUDA "AUTO" CACHE STRING "Build CUDA kernels: AUTO|ON|OFF")
set_property(CACHE VOXCAM_CUDA PROPERTY STRINGS AUTO ON OFF)
option(VOXCAM_OPENMP "Use OpenMP for CPU parallel loops" ON)
option(VOXCAM_TESTS "Build the GoogleTest suites" ON)
option(VOXCAM_BENCH "Build the benchmarks" ON)
option(VOXCAM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; tools/fuzz)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)

include(VoxcamWarnings)
include(VoxcamDeps)
include(VoxcamCuda)

add_subdirectory(core)
add_subdirectory(gcode)
add_subdirectory(planner)
add_subdirectory(simulator)
add_subdirectory(render)
add_subdirectory(tools)

if(VOXCAM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VOXCAM_FUZZ)
  add_subdirectory(tests/fuzz ${PROJECT_BINARY_DIR}/fuzz)
endif()
