# piezotune::identification: ARMAX and grey-box output-error fits of the plant in Ceres,
# with covariance, identifiability and fit scores. Depends on the core and io.
add_library(piezotune_identification
  src/fit_metrics.cpp
  src/record_model.cpp
  src/parameterization.cpp
  src/armax.cpp
  src/output_error_fit.cpp
  src/start.cpp
  src/identifiability.cpp
  src/grey_box.cpp
  src/fit_report.cpp
  src/split_check.cpp
  src/identify_inputs.cpp
  src/frf.cpp
  src/frf_check.cpp
)
add_library(piezotune::identification ALIAS piezotune_identification)
set_target_properties(piezotune_identification PROPERTIES
  EXPORT_NAME identification OUTPUT_NAME piezotune_identification
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(piezotune_identification PUBLIC piezotune::core piezotune::io Ceres::ceres)
piezotune_configure_target(piezotune_identification)
install(TARGETS piezotune_identification EXPORT piezotuneIdentificationTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
