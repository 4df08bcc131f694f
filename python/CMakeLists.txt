# The Python module (docs/python.md): the package piezotune/ (this folder's __init__.py)
# with the extension piezotune/_piezotune, built with pybind11 for the system python3
# and laid out in the build tree exactly as installed, so that
# PYTHONPATH=<build>/python python3 -c "import piezotune" works without an install.
pybind11_add_module(piezotune_python MODULE
  src/module.cpp
  src/convert.cpp
  src/files.cpp
  src/simulation.cpp
  src/identification.cpp
  src/tuning.cpp)
set_target_properties(piezotune_python PROPERTIES
  OUTPUT_NAME _piezotune
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/piezotune)
target_link_libraries(piezotune_python PRIVATE piezotune::io piezotune::identification
                                               piezotune::tuning piezotune::report)
target_compile_definitions(piezotune_python PRIVATE PIEZOTUNE_VERSION="${PROJECT_VERSION}")
piezotune_configure_target(piezotune_python)
# pybind11 hides the module's symbols; the libraries' -fvisibility stays the default.
add_custom_command(TARGET piezotune_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/piezotune/__init__.py
          ${CMAKE_CURRENT_BINARY_DIR}/piezotune/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PROJECT_SOURCE_DIR}/LICENSE
          ${CMAKE_CURRENT_BINARY_DIR}/piezotune/LICENSE)

install(TARGETS piezotune_python LIBRARY DESTINATION ${PIEZOTUNE_PYTHON_INSTALL_DIR}/piezotune)
install(FILES piezotune/__init__.py ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${PIEZOTUNE_PYTHON_INSTALL_DIR}/piezotune)

if(PIEZOTUNE_BUILD_TESTS)
  # pytest on the built package, against the real binary for the command-line comparisons.
  add_test(NAME python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES LABELS python
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PIEZOTUNE_BIN=$<TARGET_FILE:piezotune>;PIEZOTUNE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
