# docs/formats.md documents every key path of the project's own JSON files and of
# what the binary writes (tests/docs/formats_keys_test.py, about 5 s). The standard library's
# json is all it needs; /usr/bin/python3, not a pyenv on PATH. Label `docs`:
# `ctest --test-dir build -L docs` runs it alone.
set(PIEZOTUNE_DOCS_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python 3 for tests/docs (standard library only)")
add_test(NAME docs_formats_keys
         COMMAND ${PIEZOTUNE_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/formats_keys_test.py
                 $<TARGET_FILE:piezotune> ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_formats_keys PROPERTIES LABELS docs TIMEOUT 120)
# README.md at most 160 lines, and every relative link of the README and docs/ reaching a
# file and heading that exist (tests/docs/links_test.py).
add_test(NAME docs_links
         COMMAND ${PIEZOTUNE_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/links_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_links PROPERTIES LABELS docs TIMEOUT 60)
