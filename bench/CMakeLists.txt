# Google Benchmark programs (option PIEZOTUNE_BUILD_BENCHMARKS). Speed targets are
# measured here, never by timed unit tests.

# piezotune_add_benchmark(<name> SOURCES ... LIBS ...): one Google Benchmark binary.
function(piezotune_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE PIEZOTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  piezotune_configure_target(${name})
endfunction()

piezotune_add_benchmark(simulator_benchmark SOURCES simulator_benchmark.cpp LIBS piezotune::core)

piezotune_add_benchmark(csv_benchmark SOURCES csv_benchmark.cpp LIBS piezotune::io benchmark::benchmark_main)

piezotune_add_benchmark(verify_benchmark SOURCES verify_benchmark.cpp LIBS piezotune::report)

# Tuning speed (whole data/paper_spec.json; one objective evaluation per column).
piezotune_add_benchmark(tuning_benchmark SOURCES tuning_benchmark.cpp LIBS piezotune::tuning)

# Identification speed (joint fit on 200k samples, ARMAX on 50k).
piezotune_add_benchmark(identification_benchmark SOURCES identification_benchmark.cpp LIBS piezotune::identification)

# The column search before and after batching: evaluations per second and batch fill.
piezotune_add_benchmark(search_benchmark SOURCES search_benchmark.cpp LIBS piezotune::tuning)
