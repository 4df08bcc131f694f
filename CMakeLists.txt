cmake_minimum_required(VERSION 3.22)
project(piezotune VERSION 0.1.0 LANGUAGES CXX)

option(PIEZOTUNE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PIEZOTUNE_BUILD_BENCHMARKS "Build the Google Benchmark programs under bench/" OFF)
option(PIEZOTUNE_BUILD_FUZZERS "Build libFuzzer targets (needs clang and PIEZOTUNE_SANITIZE=fuzzer)" OFF)
option(PIEZOTUNE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
set(PIEZOTUNE_SANITIZE "" CACHE STRING "Sanitizers: '', 'address' (ASan+UBSan), 'thread' (TSan) or 'fuzzer' (libFuzzer, clang)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/PiezotuneTarget.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(xsimd 8 REQUIRED)  # the batch runner's SIMD lanes (src/sim/lanes*.cpp)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
# Debian ships two NLopt configs under one package name; pin the C++ one so the
# choice never depends on search order.
if(NOT NLopt_DIR AND EXISTS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx")
  set(NLopt_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx")
endif()
find_package(NLopt REQUIRED CONFIG)

add_subdirectory(src)
add_subdirectory(identification)
add_subdirectory(tuning)
add_subdirectory(report)
add_subdirectory(apps)

if(PIEZOTUNE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(PIEZOTUNE_BUILD_FUZZERS)
  if(NOT PIEZOTUNE_SANITIZE STREQUAL "fuzzer")
    message(FATAL_ERROR "PIEZOTUNE_BUILD_FUZZERS needs -DPIEZOTUNE_SANITIZE=fuzzer and clang")
  endif()
  add_subdirectory(tests/fuzz)
endif()
if(PIEZOTUNE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT piezotuneTargets NAMESPACE piezotune:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezotune)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/piezotuneConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezotune)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezotune)
