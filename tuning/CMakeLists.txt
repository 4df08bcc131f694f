# piezotune::tuning: the tuning spec (spec.json) and robust, voltage-limited gain tuning
# with NLopt over the batch simulator. Depends on the core and io; NLopt stays an
# implementation detail.
add_library(piezotune_tuning
  gain_space.cpp
  scenario_set.cpp
  objective.cpp
  assessment.cpp
  margins.cpp
  margin_requirements.cpp
  sensitivity.cpp
  worst_case.cpp
  cmaes.cpp
  lockstep.cpp
  search_stages.cpp
  cmaes_stage.cpp
  search.cpp
  tuner.cpp
  gain_table_export.cpp
  spec_file.cpp
  spec_validate.cpp
  tune_summary.cpp
  checkpoint.cpp
  tune_run.cpp
  reachability.cpp
  spec_template.cpp
)
add_library(piezotune::tuning ALIAS piezotune_tuning)
set_target_properties(piezotune_tuning PROPERTIES EXPORT_NAME tuning OUTPUT_NAME piezotune_tuning
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(piezotune_tuning PUBLIC piezotune::core piezotune::io PRIVATE NLopt::nlopt_cxx)
piezotune_configure_target(piezotune_tuning)
install(TARGETS piezotune_tuning EXPORT piezotuneTuningTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
