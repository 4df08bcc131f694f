#!/usr/bin/env bash
# Issue 13's figures (docs/scale-out.md): wall time of one process against R MPI ranks,
# one thread each, in this run, and whether the outputs are byte-identical:
#  1. `tune` of data/paper_spec.json on data/paper_model.json;
#  2. `verify` of the 10 Hz column over DRAWS draws of the identified covariance
#     (bench/data/signoff_10hz_covariance.json with its draw count replaced), every plant
#     at delays 0 and 1 with the step test and the 25-point sweep.
# Usage: bash bench/scale_out.sh [build folder, default build] [ranks, default 2] [draws, default 500]
set -euo pipefail
cd "$(dirname "$0")/.."
exe="$(pwd)/${1:-build}/apps/piezotune"
ranks="${2:-2}"
draws="${3:-500}"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
src="$(pwd)"
now() { date +%s.%N; }
timed() {  # label, command...: runs it, prints its wall time (to stderr, beside the command's output)
  local label="$1"
  shift
  local t0 t1
  t0=$(now)
  "$@"
  t1=$(now)
  awk -v l="$label" -v a="$t0" -v b="$t1" 'BEGIN { printf "%-34s %8.2f s\n", l, b - a }' | tee -a "$work/times" >&2
}
cd "$work"
cp "$src/data/paper_spec.json" "$src/data/paper_table2.json" "$src/data/paper_model.json" .
sed "s/\"samples\": 10000/\"samples\": $draws/" "$src/bench/data/signoff_10hz_covariance.json" > signoff.json
grep -q "\"samples\": $draws" signoff.json

echo "== tune data/paper_spec.json, --threads 1"
timed "tune, 1 process" "$exe" tune --model paper_model.json --spec paper_spec.json --out one.json --threads 1 --quiet > /dev/null
timed "tune, $ranks ranks" mpirun -n "$ranks" "$exe" tune --model paper_model.json --spec paper_spec.json --out many.json \
  --threads 1 --quiet > /dev/null
cmp one.json many.json && echo "gains.json: byte-identical"

echo "== verify, 10 Hz column, $draws covariance draws x 2 delays, --threads 1"
verify=(verify --model "$src/bench/data/identified_model.json" --gains "$src/bench/data/gains_10hz.json" --spec signoff.json
        --threads 1 --json --quiet)
verify_to() {  # output file: verify's exit 1 (a requirement missed) is a result here
  "$exe" "${verify[@]}" > "$1" 2> /dev/null || [ $? = 1 ]
}
verify_ranks_to() {
  mpirun -n "$ranks" "$exe" "${verify[@]}" > "$1" 2> /dev/null || [ $? = 1 ]
}
timed "verify, 1 process" verify_to one_verify.json
timed "verify, $ranks ranks" verify_ranks_to many_verify.json
grep -v '"seconds"' one_verify.json > a
grep -v '"seconds"' many_verify.json > b
cmp a b && echo "verify JSON (but its wall time): byte-identical"
sed -n 's/^ *"samples": \([0-9]*\),*$/controller samples simulated: \1/p' one_verify.json | tail -1
awk '{ t[NR] = $(NF-1) } END {
  printf "speed-up: tune %.2fx, verify %.2fx\n", t[1] / t[2], t[3] / t[4] }' "$work/times"
