# libFuzzer targets (configure with CC=clang CXX=clang++ -DPIEZOTUNE_SANITIZE=fuzzer
# -DPIEZOTUNE_BUILD_FUZZERS=ON). Each has a seed corpus in corpus/<name>/.
# Run: build/tests/fuzz/<name>_fuzzer -max_total_time=600 tests/fuzz/corpus/<name>
function(piezotune_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name}_fuzzer ${name}_fuzzer.cpp)
  target_link_libraries(${name}_fuzzer PRIVATE ${ARG_LIBS})
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  piezotune_configure_target(${name}_fuzzer)
endfunction()

piezotune_add_fuzzer(signal LIBS piezotune::core)
piezotune_add_fuzzer(model_json LIBS piezotune::io)
piezotune_add_fuzzer(gain_table LIBS piezotune::io)
piezotune_add_fuzzer(csv LIBS piezotune::io)
piezotune_add_fuzzer(spec LIBS piezotune::tuning)
