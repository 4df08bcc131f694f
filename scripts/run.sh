#!/usr/bin/env bash
# The main job on the bundled data: install, build, then scripts/main_job.sh:
#   identify the actuator from the bundled records (Ceres, joint grey-box fit),
#   tune the observer and controller gains for the paper's experimental spec (and the same
#   spec with the delay known) against the batch simulator, export the gain table for a
#   real-time target, verify it against the spec, check it with the independent numpy
#   closed loop, write an HTML report and the results tables (out/results.md).
# Usage: bash scripts/run.sh [output folder, default out/]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build_dir="${PIEZOTUNE_BUILD_DIR:-build}"
out="${1:-out}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPIEZOTUNE_BUILD_PYTHON=ON > /dev/null
# The command line, and the Python module (PYTHONPATH=build/python python3 -c "import piezotune").
cmake --build "$build_dir" -j "$(nproc)" --target piezotune piezotune_python
bash scripts/main_job.sh "$build_dir/apps/piezotune" "$out"
verify_status=$(cat "$out/verify.status")

echo
echo "gain table:  $out/gains.json"
echo "C controller: $out/controller.c, $out/controller.h    MATLAB: $out/gains.m"
echo "model:       $out/model.json    as ss: $out/model_ss.m, $out/model_ss.py"
echo "report:      $out/report.html"
echo "results:     $out/results.md (README.md \"Results\" and docs/results.md are these tables)"
if [ "$verify_status" -eq 1 ]; then
  echo "verify:      FAIL: the table misses a requirement of data/paper_spec.json (the rows above; out/results.md)"
  if [ "${PIEZOTUNE_STRICT:-0}" = 1 ]; then exit 1; fi
else
  echo "verify:      PASS"
fi
