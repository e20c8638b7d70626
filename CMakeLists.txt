# magmap: magnetic disturbance mapping and map-aided pedestrian navigation.
#
# One library per folder (navcore, calib, mapper, store); tools/ builds the
# `magmap` executable and the benchmark runner; tests/ holds the GoogleTest
# suites. Dependencies point one way: tools -> mapper -> calib -> navcore,
# store -> navcore. See docs/ARCHITECTURE.md.
cmake_minimum_required(VERSION 3.25)
project(magmap VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Magnetic disturbance maps and map-aided pedestrian dead reckoning")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
# Installed executables find the installed shared libraries beside them.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

option(MAGMAP_WERROR "Treat compiler warnings as errors" OFF)
option(MAGMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MAGMAP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(MAGMAP_BUILD_BENCH "Build the benchmark runner magmap_bench" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake /usr/share/cmake/geographiclib)
include(MagmapDependencies)
include(MagmapHelpers)

# Where the shipped data (geomagnetic model, scenarios) lives at build time and
# after installation; the executable looks in both (see navcore/data_paths).
set(MAGMAP_SOURCE_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/maps)
set(MAGMAP_INSTALL_DATA_DIR ${CMAKE_INSTALL_FULL_DATADIR}/magmap)
# Real data sets used by tests and benchmarks (read-only, beside the project).
# Default: ../shared/data beside the checkout, else the workplace's copy.
set(_magmap_shared_default ${CMAKE_CURRENT_SOURCE_DIR}/../shared/data)
if(NOT EXISTS ${_magmap_shared_default} AND EXISTS /work/shared/data)
  set(_magmap_shared_default /work/shared/data)
endif()
set(MAGMAP_SHARED_DATA_DIR ${_magmap_shared_default}
    CACHE PATH "Folder with the real sensor data sets (tests and benchmarks)")

add_subdirectory(navcore)
add_subdirectory(calib)
add_subdirectory(store)
add_subdirectory(mapper)
add_subdirectory(tools)

if(MAGMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- installation and the CMake package --------------------------------------
include(CMakePackageConfigHelpers)
install(EXPORT magmapTargets NAMESPACE magmap::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magmap)
configure_package_config_file(cmake/magmapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/magmapConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magmap)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/magmapConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/magmapConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/magmapConfigVersion.cmake
              cmake/FindGeographicLib.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magmap)
install(DIRECTORY maps/ DESTINATION ${CMAKE_INSTALL_DATADIR}/magmap)
