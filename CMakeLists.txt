cmake_minimum_required(VERSION 3.20)
# C is needed: PCL's config pulls in VTK, which needs MPI's C component (see find_package(MPI) below).
project(jointscan VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(JOINTSCAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(JOINTSCAN_BUILD_BENCHMARKS "Build the benchmarks in apps/" ON)
option(JOINTSCAN_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; docs/robustness.md)" OFF)

# Where tests look for the shared real data (they skip when it is absent).
set(JOINTSCAN_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real data for tests")

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenMesh REQUIRED)
# Boost.Graph (the graph cut's maximum flow) and disjoint sets, header-only.
find_package(Boost 1.74 REQUIRED)
# VTK (pulled in by PCL's config) needs MPI's C component to be found first.
find_package(MPI COMPONENTS C)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features registration sample_consensus surface)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# Dependencies point one way: apps -> pipeline -> segmentation -> registration -> io/estimation -> core.
add_subdirectory(core)
add_subdirectory(estimation)
add_subdirectory(io)
add_subdirectory(registration)
add_subdirectory(segmentation)
add_subdirectory(pipeline)
add_subdirectory(simulation)
add_subdirectory(apps)

if(JOINTSCAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(JOINTSCAN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "JOINTSCAN_FUZZ needs clang (configure with CC=clang CXX=clang++)")
  endif()
  add_subdirectory(tests/fuzz)
endif()
