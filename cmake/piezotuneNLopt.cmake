# Which NLopt config find_package(NLopt) should load: one rule for the build (CMakeLists.txt)
# and for the installed package (piezotuneConfig.cmake, which this file is installed next to).
#
# Debian ships two NLopt configs under one package name, /usr/lib/<multiarch>/cmake/nlopt
# (C, NLopt::nlopt) and /usr/lib/<multiarch>/cmake/nlopt_cxx (C++, NLopt::nlopt_cxx), and
# which one a plain search meets first depends on search order. piezotune links NLopt::nlopt_cxx.
#
# piezotune_nlopt_search_args(<out-var> <multiarch>): the extra find_package(NLopt CONFIG)
# arguments. A NLopt_DIR that is set (cache or normal variable) is the user's choice and is
# used as is: <out-var> is empty. Otherwise, when the Debian C++ config exists, the search is
# pinned to it (PATHS .../nlopt_cxx NO_DEFAULT_PATH); find_package then caches NLopt_DIR as
# usual and no variable of the caller is set.
function(piezotune_nlopt_search_args out multiarch)
  set(debian_dir "/usr/lib/${multiarch}/cmake/nlopt_cxx")
  if(NOT NLopt_DIR AND multiarch AND EXISTS "${debian_dir}/NLoptConfig.cmake")
    set(${out} PATHS "${debian_dir}" NO_DEFAULT_PATH PARENT_SCOPE)
  else()
    set(${out} "" PARENT_SCOPE)
  endif()
endfunction()
