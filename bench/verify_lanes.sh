#!/usr/bin/env bash
# The verify figure of docs/robust-tuning.md: `verify --threads 1` of the 10 Hz column over a 300-plant box
# set (bench/data/spec_10hz_300_plants.json, each plant at delays 0 and 1, with the step
# test and the 25-point sweep per plant), run with the lanes (PIEZOTUNE_LANES unset: the
# best instruction set) and with the scalar loop (PIEZOTUNE_LANES=scalar), one after the
# other in this run. Prints controller samples, seconds and M samples/s of each, and the
# ratio. The gains are the 10 Hz column `scripts/run.sh` tunes (bench/data/gains_10hz.json),
# verified on data/paper_model.json; verify's own pass/fail is not the benchmark's.
# Usage: bash bench/verify_lanes.sh [build folder, default build]
set -euo pipefail
cd "$(dirname "$0")/.."
exe="${1:-build}/apps/piezotune"
args=(verify --model data/paper_model.json --gains bench/data/gains_10hz.json
      --spec bench/data/spec_10hz_300_plants.json --threads 1 --json --quiet)
figure() {  # prints "samples seconds" of one verify run's JSON
  sed -n 's/^ *"\(samples\|seconds\)": \([0-9.e+-]*\),*$/\2/p' | tr '\n' ' '
  echo
}
read -r lane_samples lane_seconds < <(env -u PIEZOTUNE_LANES "$exe" "${args[@]}" 2>/dev/null | figure || true)
read -r scalar_samples scalar_seconds < <(PIEZOTUNE_LANES=scalar "$exe" "${args[@]}" 2>/dev/null | figure || true)
if [ "$lane_samples" != "$scalar_samples" ]; then
  echo "verify_lanes: the two runs simulated different sample counts ($lane_samples, $scalar_samples)" >&2
  exit 1
fi
awk -v n="$lane_samples" -v l="$lane_seconds" -v s="$scalar_seconds" 'BEGIN {
  printf "samples %d\n", n
  printf "lanes   %7.2f s  %6.2f M samples/s\n", l, n / l / 1e6
  printf "scalar  %7.2f s  %6.2f M samples/s\n", s, n / s / 1e6
  printf "ratio   %7.2fx\n", s / l
}'
