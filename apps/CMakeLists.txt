add_executable(piezotune
  main.cpp
  shared.cpp
  field_flags.cpp
  generate_command.cpp
  simulate_command.cpp
  export_command.cpp
  report_command.cpp
  verify_command.cpp
)
target_link_libraries(piezotune PRIVATE piezotune::io CLI11::CLI11)
target_compile_definitions(piezotune PRIVATE PIEZOTUNE_VERSION="${PROJECT_VERSION}")
piezotune_configure_target(piezotune)
install(TARGETS piezotune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
target_link_libraries(piezotune PRIVATE piezotune::report)
# identify, validate and frf.
target_sources(piezotune PRIVATE identify_command.cpp validate_command.cpp frf_command.cpp)
target_link_libraries(piezotune PRIVATE piezotune::identification)
# tune and spec.
target_sources(piezotune PRIVATE tune_command.cpp tune_outcome.cpp stop_on_signal.cpp spec_command.cpp)
target_link_libraries(piezotune PRIVATE piezotune::tuning)
