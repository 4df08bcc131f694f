cmake_minimum_required(VERSION 3.22)
project(piezotune VERSION 0.1.0
        DESCRIPTION "Identification, simulation and gain tuning of piezoelectric actuators in closed loop"
        LANGUAGES CXX)
# The project's licence (LICENSE; docs/library.md lists each dependency's). The package
# config sets piezotune_LICENSE, the Python package __license__.
set(PIEZOTUNE_LICENSE "Apache-2.0")

option(PIEZOTUNE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PIEZOTUNE_BUILD_BENCHMARKS "Build the Google Benchmark programs under bench/" OFF)
option(PIEZOTUNE_BUILD_FUZZERS "Build libFuzzer targets (needs clang and PIEZOTUNE_SANITIZE=fuzzer)" OFF)
option(PIEZOTUNE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(PIEZOTUNE_BUILD_PYTHON "Build the Python module piezotune (pybind11, docs/python.md)" OFF)
set(PIEZOTUNE_WITH_MPI AUTO CACHE STRING "Run batches across MPI ranks (mpirun/srun): ON, OFF or AUTO (ON when MPI is found)")
set_property(CACHE PIEZOTUNE_WITH_MPI PROPERTY STRINGS AUTO ON OFF)
set(PIEZOTUNE_SANITIZE "" CACHE STRING "Sanitizers: '', 'address' (ASan+UBSan), 'thread' (TSan) or 'fuzzer' (libFuzzer, clang)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/PiezotuneTarget.cmake)
if(PIEZOTUNE_BUILD_PYTHON)
  # The system python3 (Debian's, with python3-numpy), not one earlier on PATH (pyenv).
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.6 REQUIRED CONFIG)
  # The static libraries go into the extension module.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  set(PIEZOTUNE_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
      CACHE STRING "Where the package piezotune/ is installed, relative to the prefix (on sys.path for Debian's python3)")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(xsimd 8 REQUIRED)  # the batch runner's SIMD lanes (src/sim/lanes*.cpp)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
# Debian ships two NLopt configs under one package name; the C++ one unless NLopt_DIR is
# set (the same rule the installed piezotuneConfig.cmake follows).
include(cmake/piezotuneNLopt.cmake)
piezotune_nlopt_search_args(piezotune_nlopt_args "${CMAKE_LIBRARY_ARCHITECTURE}")
find_package(NLopt REQUIRED CONFIG ${piezotune_nlopt_args})
# The MPI C API through the C++ compiler, without the deprecated C++ bindings.
set(MPI_CXX_SKIP_MPICXX TRUE)
if(PIEZOTUNE_WITH_MPI STREQUAL "AUTO")
  find_package(MPI COMPONENTS CXX)
  set(piezotune_mpi "${MPI_CXX_FOUND}")
elseif(PIEZOTUNE_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(piezotune_mpi ON)
else()
  set(piezotune_mpi OFF)
endif()
if(piezotune_mpi)
  set(PIEZOTUNE_WITH_MPI ON)
else()
  set(PIEZOTUNE_WITH_MPI OFF)
endif()
message(STATUS "piezotune: MPI ${PIEZOTUNE_WITH_MPI}")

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
if(PIEZOTUNE_BUILD_PYTHON)
  add_subdirectory(python)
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

# The installed package (cmake/piezotuneConfig.cmake.in): one export set and targets file
# per library component, so find_package(piezotune COMPONENTS core) reads no file that
# names Ceres or NLopt.
# The library's own internal headers (include/piezotune/internal/) are not part of the API.
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN "internal" EXCLUDE)
set(piezotune_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/piezotune)
foreach(component IN ITEMS Core Io Identification Tuning Report)
  install(EXPORT piezotune${component}Targets NAMESPACE piezotune:: DESTINATION ${piezotune_cmake_dir})
endforeach()

# What the config needs to know of this build: a static library's PRIVATE dependencies are
# in its link interface ($<LINK_ONLY:...>), a shared library's are not.
get_target_property(piezotune_core_type piezotune_core TYPE)
if(PIEZOTUNE_WITH_MPI AND piezotune_core_type STREQUAL "STATIC_LIBRARY")
  set(PIEZOTUNE_CORE_NEEDS_MPI ON)
else()
  set(PIEZOTUNE_CORE_NEEDS_MPI OFF)
endif()

# SOVERSION (set with VERSION on each library) and the version file's compatibility make
# one promise: before 1.0 every minor release may break the API and ABI, so a consumer
# accepts only the same major.minor and the runtime linker only the same lib*.so.0.<minor>.
# From 1.0 both become major (SameMajorVersion, SOVERSION major); this check keeps them
# together.
foreach(library IN ITEMS piezotune_core piezotune_io piezotune_identification piezotune_tuning
                         piezotune_report)
  get_target_property(soversion ${library} SOVERSION)
  if(NOT PROJECT_VERSION_MAJOR EQUAL 0
     OR NOT soversion STREQUAL "${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}")
    message(FATAL_ERROR "${library}: SOVERSION ${soversion} with version ${PROJECT_VERSION}: "
                        "SOVERSION and the version file's COMPATIBILITY must change together")
  endif()
endforeach()

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/piezotuneConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfig.cmake
  INSTALL_DESTINATION ${piezotune_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/piezotuneConfigVersion.cmake
              cmake/piezotuneNLopt.cmake
        DESTINATION ${piezotune_cmake_dir})
