# piezotune_configure_target(<target>): C++20, warnings, optional sanitizers
# (PIEZOTUNE_SANITIZE: address = ASan+UBSan, thread = TSan, fuzzer = libFuzzer coverage + ASan+UBSan,
# clang: the build scripts/asan_build.sh makes for the whole test suite and the fuzz targets).
function(piezotune_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12 reports impossible memcpy overlaps in inlined std::string concatenation
    # ("literal" + std::string&&), GCC bug 105329; fixed in GCC 13.
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(PIEZOTUNE_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(PIEZOTUNE_SANITIZE STREQUAL "address")
    target_compile_options(${target} PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  elseif(PIEZOTUNE_SANITIZE STREQUAL "fuzzer")
    # libFuzzer builds (clang): everything instrumented, fuzz targets add -fsanitize=fuzzer.
    target_compile_options(${target} PUBLIC -fsanitize=fuzzer-no-link,address,undefined
                           -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  elseif(PIEZOTUNE_SANITIZE STREQUAL "thread")
    target_compile_options(${target} PUBLIC -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PUBLIC -fsanitize=thread)
  endif()
endfunction()
