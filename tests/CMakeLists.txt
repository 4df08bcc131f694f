include(GoogleTest)

# piezotune_add_test(<name> SOURCES ... LIBS ...): one GoogleTest binary, tests discovered.
function(piezotune_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PIEZOTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PIEZOTUNE_BINARY="$<TARGET_FILE:piezotune>")
  piezotune_configure_target(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

piezotune_add_test(core_test
  SOURCES
    model/bouc_wen_test.cpp
    model/discrete_plant_test.cpp
    model/plant_parameters_test.cpp
    model/portable_math_test.cpp
    model/actuator_gain_test.cpp
    sim/signal_test.cpp
    sim/simulator_test.cpp
    sim/feasibility_test.cpp
    sim/batch_test.cpp
    sim/paper_table2_test.cpp
    sim/lanes_test.cpp
    sim/lane_ops_test.cpp
    sim/metrics_first_principles_test.cpp
    sim/batch_equals_alone_test.cpp
    sim/control_law_test.cpp
    sim/harmonic_term_test.cpp
    sim/fields_test.cpp
  LIBS piezotune::core piezotune::io)

# The lane kernels share no inline code with the baseline (piezotune/internal/sim/lanes_group.hpp).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_test(NAME lane_symbols_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim/lane_symbols_test.sh $<TARGET_OBJECTS:piezotune_core>
           COMMAND_EXPAND_LISTS)
endif()

piezotune_add_test(apps_test
  SOURCES apps/simulate_cli_test.cpp
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(apps_test piezotune)

# Progress display, exports, report, verify.
piezotune_add_test(progress_test SOURCES io/progress_test.cpp LIBS piezotune::io)

piezotune_add_test(io_test SOURCES io/csv_test.cpp io/atomic_file_test.cpp LIBS piezotune::io)

# The export test compiles the generated C header with the system's C and C++ compilers.
find_program(PIEZOTUNE_TEST_C_COMPILER NAMES gcc cc clang)
piezotune_add_test(export_test SOURCES io/export_test.cpp io/export_ss_test.cpp LIBS piezotune::io)
target_compile_definitions(export_test PRIVATE
  PIEZOTUNE_C_COMPILER="${PIEZOTUNE_TEST_C_COMPILER}" PIEZOTUNE_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
piezotune_add_test(export_cli_test SOURCES apps/export_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(export_cli_test piezotune)

# Identification (ARMAX, grey-box output error, uncertainty, CLI).
piezotune_add_test(identification_test
  SOURCES
    identification/fit_metrics_test.cpp
    identification/record_model_test.cpp
    identification/parameterization_test.cpp
    identification/armax_test.cpp
    identification/grey_box_test.cpp
    identification/real_data_test.cpp
    identification/output_error_fit_test.cpp
    identification/intersample_test.cpp
    identification/split_check_test.cpp
    identification/frf_test.cpp
  LIBS piezotune::identification)

piezotune_add_test(bad_input_test
  SOURCES bad_input/bad_input_test.cpp
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(bad_input_test piezotune)
piezotune_add_test(report_test SOURCES report/plot_test.cpp report/report_test.cpp report/verify_test.cpp
  report/margins_section_test.cpp LIBS piezotune::report)
add_dependencies(report_test piezotune)  # margins_section_test runs `report --margins`
piezotune_add_test(report_cli_test SOURCES apps/report_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(report_cli_test piezotune)

# Browser test of the report: headless Chromium renders it, every plot is measured in the
# live page, and a screenshot is left in tests/browser/report.png. Skips (77) without
# chromium or gnuplot.
add_test(NAME report_browser_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/report_browser_test.sh
          $<TARGET_FILE:piezotune> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/browser)
set_tests_properties(report_browser_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Tuning (spec.json, decision space, robust scenario set, objective, tuner, CLI).
piezotune_add_test(tuning_test
  SOURCES
    tuning/spec_file_test.cpp
    tuning/validate_messages_test.cpp
    tuning/gain_space_test.cpp
    tuning/scenario_set_test.cpp
    tuning/objective_test.cpp
    tuning/tuner_test.cpp
    tuning/tuner_optimality_test.cpp
    tuning/search_test.cpp
    tuning/assessment_test.cpp
    tuning/gain_table_export_test.cpp
    tuning/margins_first_failure_test.cpp
    tuning/margins_brute_force_test.cpp
    tuning/sensitivity_test.cpp
  LIBS piezotune::tuning)
piezotune_add_test(tune_cli_test SOURCES tuning/tune_cli_test.cpp LIBS piezotune::tuning)
add_dependencies(tune_cli_test piezotune)
piezotune_add_test(identify_cli_test
  SOURCES identification/identify_cli_test.cpp
  LIBS piezotune::io)
add_dependencies(identify_cli_test piezotune)
piezotune_add_test(verify_cli_test SOURCES apps/verify_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(verify_cli_test piezotune)
# The user's own files (units, warnings, identified delay, size limits).
piezotune_add_test(user_data_cli_test SOURCES apps/user_data_cli_test.cpp LIBS piezotune::tuning)
add_dependencies(user_data_cli_test piezotune)
# `piezotune frf`: the bundled chirp's FRF against the model, and the refusals.
piezotune_add_test(frf_cli_test SOURCES apps/frf_cli_test.cpp LIBS piezotune::identification)
add_dependencies(frf_cli_test piezotune)
# `piezotune spec` and the refusals of what no controller can track.
piezotune_add_test(spec_cli_test SOURCES apps/spec_cli_test.cpp LIBS piezotune::tuning)
add_dependencies(spec_cli_test piezotune)
# A new user's first tune: the defaults it says it applied, and what it names when it fails.
piezotune_add_test(first_tune_cli_test SOURCES apps/first_tune_cli_test.cpp LIBS piezotune::tuning)
add_dependencies(first_tune_cli_test piezotune)

# Margin requirements through the real binary (a missed margin fails its row; refusals).
piezotune_add_test(margins_cli_test SOURCES apps/margins_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(margins_cli_test piezotune)

# The headline end to end. `tune` of data/paper_spec.json, then the spec's
# requirements checked on the fresh table (~30 s of tuning on 2 cores). Label `headline`:
# `ctest --test-dir build -L headline` runs it alone.
add_executable(headline_test apps/headline_test.cpp)
target_link_libraries(headline_test PRIVATE piezotune::io piezotune::core GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(headline_test PRIVATE
  PIEZOTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PIEZOTUNE_BINARY="$<TARGET_FILE:piezotune>")
piezotune_configure_target(headline_test)
add_dependencies(headline_test piezotune)
gtest_discover_tests(headline_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS headline)

# A new user's first hour: identify, spec, tune, verify and export on the bundled records
# (~15 s on 2 cores). Label `headline`: the sanitizer runs skip it.
add_executable(first_hour_test apps/first_hour_test.cpp)
target_link_libraries(first_hour_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(first_hour_test PRIVATE
  PIEZOTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PIEZOTUNE_BINARY="$<TARGET_FILE:piezotune>")
piezotune_configure_target(first_hour_test)
add_dependencies(first_hour_test piezotune)
gtest_discover_tests(first_hour_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS headline)

# The paper spec's margins pinned through `verify` on specs written at each margin and one
# grid step beyond (~2 min on 2 cores). Label `headline`.
add_executable(margins_pinned_test apps/margins_pinned_test.cpp)
target_link_libraries(margins_pinned_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(margins_pinned_test PRIVATE
  PIEZOTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PIEZOTUNE_BINARY="$<TARGET_FILE:piezotune>")
piezotune_configure_target(margins_pinned_test)
add_dependencies(margins_pinned_test piezotune)
gtest_discover_tests(margins_pinned_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS headline)

# Tune and verify across MPI ranks (tests/cluster/mpi_test.sh), when built with MPI.
if(PIEZOTUNE_WITH_MPI)
  add_test(NAME mpi_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/mpi_test.sh $<TARGET_FILE:piezotune>
                   ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi_test PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS mpi)
endif()

# docs/formats.md is checked against the keys of the project's files (label docs).
add_subdirectory(docs)
add_subdirectory(package)  # The installed package, per component (package_test.sh)

# The controller exported as C (export --format c). Generated at build time by
# the binary, compiled as C99 with warnings as errors and without FMA contraction (as the
# library), then driven against the simulator (export_c_test) and linked twice, with two
# prefixes, into one C program (export_c_two_prefixes).
enable_language(C)
set(export_c_dir ${CMAKE_CURRENT_BINARY_DIR}/export_c)
function(piezotune_export_c prefix gains model)
  add_custom_command(
    OUTPUT ${export_c_dir}/${prefix}.c ${export_c_dir}/${prefix}.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${export_c_dir}
    COMMAND piezotune export --format c --prefix ${prefix} --gains ${gains} --model ${model}
            --out ${export_c_dir}/${prefix}.c
    DEPENDS piezotune ${gains} ${model}
    COMMENT "export --format c --prefix ${prefix}")
endfunction()
piezotune_export_c(variants ${CMAKE_CURRENT_SOURCE_DIR}/io/data/controller_variants.json
                   ${CMAKE_CURRENT_SOURCE_DIR}/io/data/controller_model.json)
piezotune_export_c(second ${PROJECT_SOURCE_DIR}/data/paper_table2.json ${PROJECT_SOURCE_DIR}/data/paper_model.json)
add_library(export_c_code STATIC ${export_c_dir}/variants.c ${export_c_dir}/second.c)
set_target_properties(export_c_code PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(export_c_code PRIVATE -Wall -Wextra -Werror -pedantic -ffp-contract=off)
target_include_directories(export_c_code PUBLIC ${export_c_dir})
target_link_libraries(export_c_code PUBLIC m)
piezotune_add_test(export_c_test SOURCES io/export_c_test.cpp LIBS piezotune::core piezotune::io export_c_code)
add_executable(export_c_two_prefixes io/export_c_two_prefixes.c)
set_target_properties(export_c_two_prefixes PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(export_c_two_prefixes PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(export_c_two_prefixes PRIVATE export_c_code)
add_test(NAME export_c_two_prefixes COMMAND export_c_two_prefixes)
# The exported 10 Hz column of the paper spec's table, through the C API, against the
# independent checker's exact plant (scripts/independent_check/, numpy): the simulator's error.
set(PIEZOTUNE_NUMPY_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python 3 with numpy, for the independent checker")
add_test(NAME independent_exported_controller
         COMMAND ${PIEZOTUNE_NUMPY_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/independent_check/exported_controller.py
                 --binary $<TARGET_FILE:piezotune> --cc ${CMAKE_C_COMPILER}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/independent_exported_controller)
set_tests_properties(independent_exported_controller PROPERTIES TIMEOUT 120)
# The exported MATLAB model (export --format ss-matlab) run in Octave with its control package:
# freqresp of sys_c and sys_d against the model's exact response; skipped without Octave.
add_test(NAME export_ss_octave
         COMMAND ${PIEZOTUNE_NUMPY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/io/export_ss_octave.py
                 --binary $<TARGET_FILE:piezotune> --source ${PROJECT_SOURCE_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/export_ss_octave)
set_tests_properties(export_ss_octave PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
# The unipolar 0-10 V spec, tuned and then checked by the independent closed loop.
add_test(NAME independent_unipolar
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/independent/unipolar_test.sh $<TARGET_FILE:piezotune>
                 ${PIEZOTUNE_NUMPY_PYTHON} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/independent_unipolar)
set_tests_properties(independent_unipolar PROPERTIES TIMEOUT 600 LABELS "headline;independent")
# S and T of the nominal loop (verify --sensitivity) against the independent stepped sines.
add_test(NAME independent_sensitivity
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/independent/sensitivity_test.sh $<TARGET_FILE:piezotune>
                 ${PIEZOTUNE_NUMPY_PYTHON} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/independent_sensitivity)
set_tests_properties(independent_sensitivity PROPERTIES TIMEOUT 600 LABELS independent)
# The results tables of README.md and docs/results.md against a fresh run of the main job's
# steps (scripts/main_job.sh: identify, two tunes, verify, the independent check, the
# report), and a hand-edited number refused (a few minutes on 2 cores).
add_test(NAME results_tables
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/results_tables_test.sh $<TARGET_FILE:piezotune>
                 ${CMAKE_CURRENT_BINARY_DIR}/results_tables)
set_tests_properties(results_tables PROPERTIES TIMEOUT 1800 LABELS headline)
