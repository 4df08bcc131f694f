#!/usr/bin/env bash
# The scale-out figures (docs/scale-out.md): wall time of one process against R MPI ranks,
# one thread each, in this run, and whether the outputs are byte-identical:
#  1. `tune` of data/paper_spec.json on data/paper_model.json;
#  2. `verify` of the 10 Hz column over DRAWS draws of the identified covariance
#     (bench/data/signoff_10hz_covariance.json with its draw count replaced), every plant
#     at delays 0 and 1 with the step test and the 25-point sweep.
# The tune runs as PAIRS alternating pairs (one process, then R ranks), since the speed of
# a shared machine drifts over minutes; it prints each pair's ratio and the median.
# Usage: bash bench/scale_out.sh [build folder, default build] [ranks, default 2] [draws, default 500] [pairs, default 3]
set -euo pipefail
cd "$(dirname "$0")/.."
exe="$(pwd)/${1:-build}/apps/piezotune"
ranks="${2:-2}"
draws="${3:-500}"
pairs="${4:-3}"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# More ranks than cores only when asked (oversubscribed, OpenMPI polls with sched_yield).
if [ "$ranks" -gt "$(nproc)" ]; then export OMPI_MCA_rmaps_base_oversubscribe=1; fi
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

echo "== tune data/paper_spec.json, --threads 1, $pairs pairs"
for p in $(seq 1 "$pairs"); do
  timed "tune, 1 process" "$exe" tune --model paper_model.json --spec paper_spec.json --out one.json --threads 1 --quiet > /dev/null
  timed "tune, $ranks ranks" mpirun -n "$ranks" "$exe" tune --model paper_model.json --spec paper_spec.json --out many.json \
    --threads 1 --quiet > /dev/null
  cmp one.json many.json || { echo "pair $p: gains.json differ" >&2; exit 1; }
done
echo "gains.json: byte-identical in every pair"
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
awk -v pairs="$pairs" '{ t[NR] = $(NF-1) } END {
  for (p = 1; p <= pairs; ++p) { r[p] = t[2 * p - 1] / t[2 * p]; printf "tune pair %d: %.2fx\n", p, r[p] }
  for (i = 1; i <= pairs; ++i) for (j = i + 1; j <= pairs; ++j) if (r[j] < r[i]) { x = r[i]; r[i] = r[j]; r[j] = x }
  median = pairs % 2 ? r[(pairs + 1) / 2] : (r[pairs / 2] + r[pairs / 2 + 1]) / 2
  printf "speed-up: tune %.2fx (median of %d pairs), verify %.2fx\n", median, pairs, t[2 * pairs + 1] / t[2 * pairs + 2] }' "$work/times"
