#!/usr/bin/env bash
# The installed package, against a temporary prefix:
#   (a) cmake --install of the build tree: one targets file per library component, the NLopt
#       helper, no Debian path baked in, core and io naming neither Ceres nor NLopt;
#   (b) examples/consumer with COMPONENTS core, Ceres and NLopt disabled: builds, runs, and
#       reads no piezotune file but the config and the core targets;
#   (c) examples/consumer with every library component: read_model prints the model;
#   (d) an unknown component fails with its name and the valid ones;
#   (e) a consumer's NLopt_DIR is respected: an empty folder makes tuning fail on NLopt,
#       a folder with a stand-in NLoptConfig.cmake is the one loaded;
#   (f) optional components: identification (Ceres), tuning (NLopt) or python (not built)
#       missing do not fail,
#       python asked for as required fails saying piezotune was built without it (or,
#       built with PIEZOTUNE_BUILD_PYTHON, is found with piezotune_PYTHON_DIR/piezotune);
#   (g) built with Python: the installed module imports from piezotune_PYTHON_DIR.
# Usage: package_test.sh <cmake> <build dir> <source dir> <generator> <c++ compiler> <config>
set -u
cmake=$1 build=$2 source=$3 generator=$4 cxx=$5 config=$6
build_python=$(sed -n 's/^PIEZOTUNE_BUILD_PYTHON:[A-Z]*=//p' "$build/CMakeCache.txt")

work=$(mktemp -d "${TMPDIR:-/tmp}/piezotune_package_test.XXXXXX")
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }

# configure <name> <project dir> <cmake args>...: configures into $work/<name>, output in
# $work/<name>.log; returns cmake's exit code.
configure() {
  local name=$1 project=$2
  shift 2
  "$cmake" -S "$project" -B "$work/$name" -G "$generator" -DCMAKE_BUILD_TYPE="$config" \
    -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$prefix" "$@" >"$work/$name.log" 2>&1
}
show() { sed 's/^/    /' "$work/$1.log" | tail -n 25; }
# logged <name> <text>: <text> is in $work/<name>.log, whose messages CMake rewraps.
logged() { tr -s ' \n' '  ' <"$work/$1.log" | grep -qF -- "$2"; }

# (a) install
if ! "$cmake" --install "$build" --prefix "$prefix" --config "$config" >"$work/install.log" 2>&1; then
  show install
  echo "FAIL: cmake --install $build"
  exit 1
fi
package=$(dirname "$(find "$prefix" -name piezotuneConfig.cmake | head -n 1)")
for component in Core Io Identification Tuning Report; do
  [[ -f $package/piezotune${component}Targets.cmake ]] || fail "(a) no piezotune${component}Targets.cmake"
done
[[ -f $package/piezotuneNLopt.cmake ]] || fail "(a) piezotuneNLopt.cmake not installed"
[[ ! -e $package/piezotuneTargets.cmake ]] || fail "(a) the all-in-one piezotuneTargets.cmake is installed"
if grep -lE '[A-Za-z0-9_.-]/cmake/nlopt|set\(NLopt_DIR' "$package"/*.cmake; then
  fail "(a) an NLopt folder is baked into the files above"
fi
if grep -lE 'Ceres|NLopt' "$package"/piezotune{Core,Io}Targets*.cmake; then
  fail "(a) the core or io targets name Ceres or NLopt (files above)"
fi
((failures == 0)) && pass "(a) installed, one targets file per component"

# (b) core only: no Ceres, no NLopt, no piezotune file but the config and the core targets
# (every other installed file is traced, and the trace must stay empty)
trace_others=()
for file in "$package"/*.cmake; do
  [[ $(basename "$file") =~ ^piezotune(Config|ConfigVersion|CoreTargets(-[a-z]+)?)\.cmake$ ]] ||
    trace_others+=("--trace-source=$file")
done
if configure core "$source/examples/consumer" -DCONSUMER_COMPONENTS=core \
     -DCMAKE_DISABLE_FIND_PACKAGE_Ceres=ON -DCMAKE_DISABLE_FIND_PACKAGE_NLopt=ON \
     "${trace_others[@]}" --trace-redirect="$work/core.trace"; then
  read_files=$(sed -n 's|^\(/[^(]*\)(.*|\1|p' "$work/core.trace" | sort -u | xargs -r -n1 basename)
  [[ -z $read_files ]] || fail "(b) COMPONENTS core read:" $read_files
  if "$cmake" --build "$work/core" -j2 >"$work/core-build.log" 2>&1; then
    output=$("$work/core/simulate_default" 2>&1)
    if [[ $output =~ ^samples\ [0-9]+,\ diverged\ no,\ max\ error\ [0-9.]+\ % ]]; then
      pass "(b) core only: $output"
    else
      fail "(b) simulate_default printed: $output"
    fi
    [[ ! -e $work/core/read_model ]] || fail "(b) read_model built without the io component"
  else
    show core-build
    fail "(b) the core-only consumer does not build"
  fi
else
  show core
  fail "(b) the core-only consumer does not configure without Ceres and NLopt"
fi

# (c) every library component (CONSUMER_COMPONENTS empty: find_package without components)
if configure all "$source/examples/consumer" -DCONSUMER_COMPONENTS=; then
  if "$cmake" --build "$work/all" -j2 >"$work/all-build.log" 2>&1; then
    output=$("$work/all/read_model" "$source/data/paper_model.json" 2>&1)
    if [[ $output =~ ^natural\ frequency\ [0-9.]+\ Hz ]]; then
      pass "(c) all components: $output"
    else
      fail "(c) read_model printed: $output"
    fi
  else
    show all-build
    fail "(c) the consumer does not build with every component"
  fi
else
  show all
  fail "(c) the consumer does not configure with every component"
fi

# (d) an unknown component
if configure unknown "$source/examples/consumer" "-DCONSUMER_COMPONENTS=core;tunning"; then
  fail "(d) COMPONENTS core tunning configured"
elif logged unknown 'unknown component(s): tunning. Valid components: core, io, identification, tuning, report, python'; then
  pass "(d) unknown component refused"
else
  show unknown
  fail "(d) no message naming the unknown component and the valid ones"
fi

# (e) the consumer's NLopt_DIR: an empty folder, then a stand-in config
mkdir -p "$work/no-nlopt" "$work/own-nlopt"
if configure nlopt "$source/examples/consumer" -DCONSUMER_COMPONENTS=tuning -DNLopt_DIR="$work/no-nlopt"; then
  fail "(e) NLopt_DIR=<empty folder> configured: the consumer's NLopt_DIR was replaced"
elif logged nlopt 'NLopt'; then
  pass "(e) NLopt_DIR=<empty folder>: tuning fails on NLopt"
else
  show nlopt
  fail "(e) NLopt_DIR=<empty folder> failed, but not on NLopt"
fi
cat >"$work/own-nlopt/NLoptConfig.cmake" <<'EOF'
message(STATUS "the consumer's own NLopt config")
add_library(NLopt::nlopt_cxx INTERFACE IMPORTED)
EOF
if configure own-nlopt "$source/tests/package/probe" -DPROBE_COMPONENTS=tuning \
     -DNLopt_DIR="$work/own-nlopt" && logged own-nlopt "the consumer's own NLopt config"; then
  pass "(e) NLopt_DIR=<own config>: that config is loaded"
else
  show own-nlopt
  fail "(e) NLopt_DIR=<own config> is not the config loaded"
fi

# (f) optional components; python is missing when the build has no Python module, or when
# its installed folder is gone (removed here, after the checks that need it).
if [[ $build_python =~ ^(ON|TRUE|YES|1)$ ]]; then
  python_missing='optional component python: no Python package at '
else
  python_missing='optional component python: piezotune was built without PIEZOTUNE_BUILD_PYTHON'
fi
optional_probe() {
  configure optional "$source/tests/package/probe" -DPROBE_COMPONENTS=core \
    "-DPROBE_OPTIONAL_COMPONENTS=identification;tuning;python" -DCMAKE_DISABLE_FIND_PACKAGE_Ceres=ON \
    -DNLopt_DIR="$work/no-nlopt"
}
if [[ $build_python =~ ^(ON|TRUE|YES|1)$ ]]; then
  # With the package installed, the optional python component is found beside the missing ones.
  if optional_probe && logged optional "probe: python found 'TRUE'" && logged optional "probe: tuning found 'FALSE'"; then
    pass "(f) optional python found while identification and tuning are missing"
  else
    show optional
    fail "(f) optional python not found beside missing components"
  fi
fi
if [[ $build_python =~ ^(ON|TRUE|YES|1)$ ]]; then
  python_package=$(find "$prefix" -type d -name piezotune -path '*-packages/*' | head -n 1)
  [[ -n $python_package ]] && mv "$python_package" "$python_package.moved"
fi
if optional_probe &&
   logged optional "probe: core found 'TRUE'" && logged optional "probe: identification found 'FALSE'" &&
   logged optional "probe: tuning found 'FALSE'" && logged optional "probe: python found 'FALSE'" &&
   logged optional "$python_missing"; then
  pass "(f) missing optional components identification, tuning and python do not fail"
else
  show optional
  fail "(f) OPTIONAL_COMPONENTS identification tuning python (all missing)"
fi
[[ -n ${python_package:-} ]] && mv "$python_package.moved" "$python_package"
if [[ $build_python =~ ^(ON|TRUE|YES|1)$ ]]; then
  if configure python "$source/tests/package/probe" -DPROBE_COMPONENTS=python &&
     python_dir=$(sed -n 's/^-- probe: python dir .\(.*\).$/\1/p' "$work/python.log") &&
     [[ -d $python_dir/piezotune ]]; then
    pass "(f) COMPONENTS python: piezotune_PYTHON_DIR $python_dir"
    # The installed package imports and runs from there (the extension holds the static
    # libraries; nothing of the build tree is needed).
    python=$(sed -n 's/^Python3_EXECUTABLE:[A-Z]*=//p' "$build/CMakeCache.txt")
    if out=$(cd "$work" && PYTHONPATH=$python_dir "$python" -c \
         'import piezotune as pt; m = pt.Model.from_dict({"schema": "piezotune.model", "version": 1, "parameters": {"a": 4.4209e-9, "b": 3.7378e-6, "dp": 6.8e-6, "A": 3.08e-6, "B": 0.2556, "C": 0.0411, "U": 10}}); print(pt.__file__, m.parameters["dp"])' 2>&1) &&
       [[ $out == "$python_dir/piezotune/__init__.py 6.8e-06" ]]; then
      pass "(g) the installed module imports: $out"
    else
      fail "(g) the installed module does not import from $python_dir: $out"
    fi
  else
    show python
    fail "(f) COMPONENTS python: not found, or no piezotune/ in piezotune_PYTHON_DIR"
  fi
elif configure python "$source/tests/package/probe" -DPROBE_COMPONENTS=python; then
  fail "(f) COMPONENTS python configured on a build without Python"
elif logged python 'component python: piezotune was built without PIEZOTUNE_BUILD_PYTHON'; then
  pass "(f) COMPONENTS python: built without PIEZOTUNE_BUILD_PYTHON"
else
  show python
  fail "(f) COMPONENTS python failed without the message"
fi

if ((failures > 0)); then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all package checks passed"
