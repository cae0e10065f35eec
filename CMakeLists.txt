cmake_minimum_required(VERSION 3.25)
project(stardag VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(STARDAG_BUILD_TESTS "Build the test suite" ON)
option(STARDAG_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(STARDAG_NATIVE "Build for this machine's processor (-march=native); OFF for portable binaries" ON)

# Floating-point contraction (FMA) stays off in every build: with it the compiler may fuse
# a*b + c*d into either order, and the pair terms of the force loops must stay bitwise
# symmetric in i and j. Without it the native build gives bitwise the generic one's results.
add_compile_options(-ffp-contract=off)
if(STARDAG_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native STARDAG_HAS_MARCH_NATIVE)
  if(STARDAG_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  else()
    message(WARNING "STARDAG_NATIVE: the compiler does not take -march=native; building generic")
  endif()
endif()

# Debian's parallel HDF5 lives in its own prefix; prefer it over the serial one.
set(HDF5_PREFER_PARALLEL ON)
if(EXISTS /usr/lib/x86_64-linux-gnu/hdf5/openmpi)
  list(PREPEND CMAKE_PREFIX_PATH /usr/lib/x86_64-linux-gnu/hdf5/openmpi)
endif()

find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(TBB REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(GSL REQUIRED)
find_package(METIS)
if(NOT METIS_FOUND)
  message(FATAL_ERROR "stardag needs METIS for domain.method metis (Debian: libmetis-dev)")
endif()
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "stardag needs HDF5 built for MPI (Debian: libhdf5-openmpi-dev)")
endif()

# Common warnings for every target of ours.
add_library(stardag_warnings INTERFACE)
target_compile_options(stardag_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)

# The version string carries the git commit the binary was built from.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  OUTPUT_VARIABLE STARDAG_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT STARDAG_GIT_COMMIT)
  set(STARDAG_GIT_COMMIT unknown)
endif()

add_subdirectory(physics)
add_subdirectory(src)
add_subdirectory(io)
add_subdirectory(tasks)

add_executable(stardag src/app/main.cpp)
target_link_libraries(stardag PRIVATE stardag_engine stardag_warnings)

if(STARDAG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
