# Configure-only probe of the installed config (package_test.sh): asks for
# PROBE_COMPONENTS and PROBE_OPTIONAL_COMPONENTS and prints what was found.
cmake_minimum_required(VERSION 3.22)
project(piezotune_probe LANGUAGES CXX)
find_package(piezotune REQUIRED COMPONENTS ${PROBE_COMPONENTS}
             OPTIONAL_COMPONENTS ${PROBE_OPTIONAL_COMPONENTS})
foreach(component IN ITEMS core io identification tuning report python)
  message(STATUS "probe: ${component} found '${piezotune_${component}_FOUND}'")
endforeach()
message(STATUS "probe: python dir '${piezotune_PYTHON_DIR}'")
