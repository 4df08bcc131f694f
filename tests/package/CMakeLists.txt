# The installed package: install this build tree into a temporary prefix and
# build examples/consumer and a probe against it, per component (package_test.sh). It only
# reads the build tree (and writes its install_manifest.txt); RUN_SERIAL because it builds.
add_test(NAME package_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh
          ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${CMAKE_GENERATOR}
          ${CMAKE_CXX_COMPILER} $<CONFIG>)
set_tests_properties(package_test PROPERTIES LABELS package RUN_SERIAL TRUE TIMEOUT 300)
