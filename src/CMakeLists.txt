# piezotune::core: the plant, observer, controller, signals, the one simulation loop
# and the batch runner. Depends on Eigen and TBB only.
add_library(piezotune_core
  model/constraint.cpp
  model/error.cpp
  model/plant_parameters.cpp
  control/gain_set.cpp
  sim/signal.cpp
  sim/scenario.cpp
  sim/simulator.cpp
  sim/metrics.cpp
  sim/feasibility.cpp
  sim/batch.cpp
  sim/parallel.cpp
)
add_library(piezotune::core ALIAS piezotune_core)
set_target_properties(piezotune_core PROPERTIES EXPORT_NAME core OUTPUT_NAME piezotune_core)
target_include_directories(piezotune_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(piezotune_core PUBLIC Eigen3::Eigen TBB::tbb)
piezotune_configure_target(piezotune_core)

# piezotune::io: files (CSV, model.json, gains.json, spec.json), atomic writes, checksums.
add_library(piezotune_io
  io/atomic_file.cpp
  io/sha256.cpp
  io/json_util.cpp
  io/model_file.cpp
  io/gain_table.cpp
  io/results_io.cpp
  io/csv.cpp
  io/csv_columns.cpp
)
add_library(piezotune::io ALIAS piezotune_io)
set_target_properties(piezotune_io PROPERTIES EXPORT_NAME io OUTPUT_NAME piezotune_io)
target_link_libraries(piezotune_io PUBLIC piezotune_core nlohmann_json::nlohmann_json)
piezotune_configure_target(piezotune_io)
target_compile_definitions(piezotune_io PRIVATE PIEZOTUNE_VERSION="${PROJECT_VERSION}")

install(TARGETS piezotune_core piezotune_io EXPORT piezotuneTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# Progress display on stderr (issue 5).
target_sources(piezotune_io PRIVATE io/progress.cpp)
target_sources(piezotune_io PRIVATE io/export.cpp)

