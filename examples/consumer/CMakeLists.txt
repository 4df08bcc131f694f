# A project that uses an installed piezotune:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<piezotune prefix>
#         [-DCONSUMER_COMPONENTS="core"]
cmake_minimum_required(VERSION 3.22)
project(piezotune_consumer LANGUAGES CXX)

# The piezotune components to ask for; empty asks for every library component. Asking for
# core alone finds only Eigen and TBB (and MPI if piezotune was built with it).
set(CONSUMER_COMPONENTS "core" CACHE STRING "piezotune components, e.g. core or core;io")
find_package(piezotune 0.1 REQUIRED COMPONENTS ${CONSUMER_COMPONENTS})

# One closed-loop run of the default plant (piezotune::core).
add_executable(simulate_default simulate_default.cpp)
target_link_libraries(simulate_default PRIVATE piezotune::core)

# Reading a model.json (piezotune::io), when that component was asked for.
if(TARGET piezotune::io)
  add_executable(read_model read_model.cpp)
  target_link_libraries(read_model PRIVATE piezotune::io)
endif()
