# piezotune::report: verify (a gain table against a spec, over its robust set) and the
# one-page HTML report with gnuplot SVG plots. The top library layer: it uses tuning's
# robust set and assessment, and nothing below points up to it.
add_library(piezotune_report
  src/plot.cpp
  src/html.cpp
  src/report.cpp
  src/gain_sections.cpp
  src/margin_sections.cpp
  src/sensitivity_sections.cpp
  src/frf_section.cpp
  src/verify.cpp
)
add_library(piezotune::report ALIAS piezotune_report)
set_target_properties(piezotune_report PROPERTIES EXPORT_NAME report OUTPUT_NAME piezotune_report
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(piezotune_report PUBLIC piezotune::io piezotune::identification piezotune::tuning)
piezotune_configure_target(piezotune_report)
install(TARGETS piezotune_report EXPORT piezotuneReportTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
