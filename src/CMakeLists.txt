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
  sim/cluster.cpp
  sim/parallel.cpp
  sim/lanes.cpp
)
add_library(piezotune::core ALIAS piezotune_core)
# SOVERSION 0.<minor> while the major is 0: the package version file's SameMinorVersion
# (CMakeLists.txt, install section, which checks the two agree).
set_target_properties(piezotune_core PROPERTIES EXPORT_NAME core OUTPUT_NAME piezotune_core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(piezotune_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The lane path (src/sim/lanes*.cpp) on xsimd, header-only, instruction set chosen at run
# time; its results are bit-identical to the scalar loop only without FMA contraction.
# Headers only (the xsimd target would also link xtl, which the lanes do not use).
target_link_libraries(piezotune_core PUBLIC Eigen3::Eigen TBB::tbb)
# MPI (docs/scale-out.md): RunBatch across the ranks of an mpirun/srun job; the C API only.
if(PIEZOTUNE_WITH_MPI)
  target_link_libraries(piezotune_core PRIVATE MPI::MPI_CXX)
  set_source_files_properties(sim/cluster.cpp PROPERTIES COMPILE_DEFINITIONS PIEZOTUNE_WITH_MPI=1)
endif()
target_include_directories(piezotune_core SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(piezotune_core PRIVATE -ffp-contract=off)
# The lane kernels are x86-64 only (SSE2, AVX2, AVX-512); elsewhere RunBatch runs scalar.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(piezotune_core PRIVATE sim/lanes_sse2.cpp sim/lanes_avx2.cpp sim/lanes_avx512.cpp)
  target_compile_definitions(piezotune_core PRIVATE PIEZOTUNE_X86_LANES=1)
endif()
# The kernels inline the loop's functions whole (GCC's default limit left the Bouc-Wen
# jump, exp and tanh as calls, and a call spills every live vector register): faster in
# each of three interleaved A/B runs of simulator_benchmark on AVX2 (by 3 to 12 %). The
# AVX2 kernel's twin batches (piezotune/internal/sim/lanes_twin.hpp) double the kernel's size, past
# GCC's growth limits for a large function, which left the jump a call again: the twin
# was 1.03x one batch so, 1.15-1.24x inlined (simulator_benchmark, tuned variant). And no
# loop becomes a libc call: GCC made PlantUpdate::Step's copy of the state a memcpy, twice
# a sample, and a call spills every live vector register (1.16x without, same benchmark).
set(PIEZOTUNE_LANE_INLINING "$<$<CXX_COMPILER_ID:GNU>:-finline-limit=3000;--param=large-function-growth=1000;--param=inline-unit-growth=1000;-fno-tree-loop-distribute-patterns>")
set_source_files_properties(sim/lanes_sse2.cpp PROPERTIES COMPILE_OPTIONS "${PIEZOTUNE_LANE_INLINING}")
set_source_files_properties(sim/lanes_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;${PIEZOTUNE_LANE_INLINING}")
set_source_files_properties(sim/lanes_avx512.cpp PROPERTIES COMPILE_OPTIONS
  "-mavx512f;-mavx512cd;-mavx512dq;${PIEZOTUNE_LANE_INLINING};$<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>;$<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>")
# (GCC 12 warns about _mm512_undefined_pd/_epi32 inside its own avx512fintrin.h.)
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
  io/units.cpp
  io/scenario_overrides.cpp
)
add_library(piezotune::io ALIAS piezotune_io)
set_target_properties(piezotune_io PROPERTIES EXPORT_NAME io OUTPUT_NAME piezotune_io
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(piezotune_io PUBLIC piezotune_core nlohmann_json::nlohmann_json)
piezotune_configure_target(piezotune_io)
target_compile_definitions(piezotune_io PRIVATE PIEZOTUNE_VERSION="${PROJECT_VERSION}")

install(TARGETS piezotune_core EXPORT piezotuneCoreTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS piezotune_io EXPORT piezotuneIoTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# Progress display on stderr.
target_sources(piezotune_io PRIVATE io/progress.cpp)
target_sources(piezotune_io PRIVATE io/export.cpp io/export_c.cpp io/export_ss.cpp)

