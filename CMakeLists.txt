# sqgrasp: grasping unknown objects in clutter by superquadric representation.
cmake_minimum_required(VERSION 3.22)
project(sqgrasp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Release keeps assertions: a robot should stop on a broken invariant, not run on.
# -g1: line tables, for backtraces and profiles of the shipped build. CI builds without them
# (tools/bootstrap.sh): GCC generates the same code with or without -g, and the tables cost
# up to 30 % of a file's compile time (fitter.cpp: 17.4 against 12.2 CPU-s; README
# "Sanitizers").
option(SQGRASP_DEBUG_INFO "Release builds carry line tables (-g1)" ON)
if(SQGRASP_DEBUG_INFO)
  set(CMAKE_CXX_FLAGS_RELEASE "-O2 -g1")
  set(CMAKE_C_FLAGS_RELEASE "-O2 -g1")
else()
  set(CMAKE_CXX_FLAGS_RELEASE "-O2")
  set(CMAKE_C_FLAGS_RELEASE "-O2")
endif()

option(SQGRASP_WERROR "Treat warnings as errors (CI)" OFF)
option(SQGRASP_BUILD_TESTS "Build the GoogleTest suite" ON)

option(SQGRASP_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SQGRASP_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang; implies ASan + UBSan)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(SQGRASP_WERROR)
  add_compile_options(-Werror)
endif()
# Any undefined behaviour or memory error ends the process (a test then fails).
if(SQGRASP_SANITIZE OR SQGRASP_FUZZ)
  # -O1: the usual level for ASan (readable reports, about half the build time of -O2);
  # -g1 always here: the reports name file and line.
  set(CMAKE_CXX_FLAGS_RELEASE "-O1 -g1")
  set(CMAKE_C_FLAGS_RELEASE "-O1 -g1")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  # Instrumented code at -O1 is not vectorized where `#pragma omp simd` asks for it (the
  # fitter): clang's note of that is no finding.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options(-Wno-pass-failed)
  endif()
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
  # LLVM's linker (Debian lld-14): the sanitized executables link in a fraction of the CPU
  # time of GNU ld. The Release build keeps the default toolchain.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_link_options(-fuse-ld=lld-14)
  endif()
endif()
if(SQGRASP_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SQGRASP_FUZZ needs clang (Debian clang-14): -DCMAKE_CXX_COMPILER=clang++-14")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(PNG REQUIRED)
find_package(liblzf REQUIRED)  # Debian liblzf-dev: PCD binary_compressed
find_package(Threads REQUIRED)

# Shared data (real clouds) lives outside the project, next to it.
# The shared folder sits beside the checkout; a clone made elsewhere finds the
# workplace's copy, or is pointed at one with -DSQGRASP_DATA_DIR=...
set(_sqgrasp_data "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
if(NOT EXISTS "${_sqgrasp_data}/README.md" AND EXISTS "/work/shared/data/README.md")
  set(_sqgrasp_data "/work/shared/data")
endif()
set(SQGRASP_DATA_DIR "${_sqgrasp_data}" CACHE PATH "Folder of the real point clouds")
if(NOT EXISTS "${SQGRASP_DATA_DIR}/README.md")
  message(WARNING "Real point clouds not found in ${SQGRASP_DATA_DIR}: the tests that read them will fail")
endif()

add_subdirectory(src)
add_subdirectory(hal)
add_subdirectory(tools)
# The fuzzers' coverage instrumentation on the libraries whose code they exist to explore:
# the readers of untrusted input (io: PCD, PLY, PNG; config: the YAML loader and its
# checks; capture: recordings; hal, hal_udp, hal_sim: the CAN/CANopen decoders and the UDP
# bus) and what those call (base, core). Not on the perception, fit, grasp, pipeline,
# robot, runtime, draw and sim libraries: the fuzz targets reach them only through the
# options' range checks, and the edge and comparison counters doubled the run time of the
# sanitized test suite in them (README "Sanitizers"); nor on the programs and tests.
if(SQGRASP_FUZZ)
  foreach(_target sqgrasp_base sqgrasp_core sqgrasp_io sqgrasp_config sqgrasp_capture
                  sqgrasp_hal sqgrasp_hal_udp sqgrasp_hal_sim)
    target_compile_options(${_target} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
endif()

# Install: the programs, the default configuration under etc, the systemd unit, the
# pipeline's libraries with their headers, a CMake package (find_package(sqgrasp):
# sqgrasp::pipeline ...) and sqgrasp.pc. README "Install and run as a service".
include(cmake/install.cmake)
if(SQGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SQGRASP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
