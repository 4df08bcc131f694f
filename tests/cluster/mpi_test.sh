#!/usr/bin/env bash
# MPI (docs/scale-out.md), on this machine's ranks (--oversubscribe: 3 ranks on 2 cores):
#  - tune and verify on 1 process, 1, 2 and 3 ranks give byte-identical gains.json and
#    verify JSON (verify's "seconds" aside: a wall time), simulate of a sweep on 3 ranks
#    the same metrics;
#  - bad input on one rank, ranks that read different inputs or run another SIMD lane
#    width, end the job with exit 2, one message naming the file or the cause, and
#    nothing written;
#  - a rank killed mid-run ends the job with a non-zero exit; the previous table stays;
#  - SIGUSR1 on mpirun (passed on to every rank) stops the tune as SIGINT does a process:
#    exit 130 and the best table so far, written once.
# Usage: mpi_test.sh PIEZOTUNE_BINARY SOURCE_DIR MPIEXEC
set -uo pipefail
bin="$1"
src="$2"
mpiexec="$3"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
cp "$src/data/paper_model.json" model.json
cp "$src/tests/cluster/small_spec.json" spec.json
failures=0
fail() {
  echo "FAIL: $*" >&2
  failures=$((failures + 1))
}
run() {  # ranks (0: no mpirun), then the piezotune arguments
  local ranks="$1"
  shift
  if [ "$ranks" = 0 ]; then "$bin" "$@"; else "$mpiexec" -n "$ranks" "$bin" "$@"; fi
}

# 1. The same table and verify rows on 1 process and 1, 2, 3 ranks.
for ranks in 0 1 2 3; do
  run "$ranks" tune --model model.json --spec spec.json --out "gains_$ranks.json" --threads 1 --quiet > /dev/null 2>&1 ||
    fail "tune on $ranks ranks exited $?"
  run "$ranks" verify --model model.json --gains gains_0.json --spec spec.json --json --threads 1 --quiet \
    > "verify_$ranks.json" 2> /dev/null
  status=$?
  [ "$status" -le 1 ] || fail "verify on $ranks ranks exited $status"
  grep -v '"seconds"' "verify_$ranks.json" > "verify_$ranks.rows"
done
[ -s gains_0.json ] || fail "no gains_0.json"
grep -q '"rows"\|"columns"' verify_0.json || fail "verify_0.json has no rows"
for ranks in 1 2 3; do
  cmp -s gains_0.json "gains_$ranks.json" || fail "gains.json on $ranks ranks differs from one process"
  cmp -s verify_0.rows "verify_$ranks.rows" || fail "verify JSON on $ranks ranks differs from one process"
done
# The batched search (CMA-ES from 3 starts and its lockstep polishes): the same table on 1
# process and 1, 2, 3 ranks.
sed -e 's/"global": "isres",/"global": "cmaes", "starts": 3,/' -e 's/"global_evaluations": 40,/"global_evaluations": 240,/' \
  spec.json > batched.json
grep -q '"cmaes"' batched.json || fail "batched.json is not a CMA-ES spec"
for ranks in 0 1 2 3; do
  run "$ranks" tune --model model.json --spec batched.json --out "batched_$ranks.json" --threads 1 --quiet \
    > /dev/null 2>&1 || fail "batched tune on $ranks ranks exited $?"
done
grep -q '"agreeing_starts"' batched_0.json || fail "batched_0.json has no agreement count"
for ranks in 1 2 3; do
  cmp -s batched_0.json "batched_$ranks.json" || fail "the batched search on $ranks ranks differs from one process"
done
ls -A | grep -q '\.tmp\.' && fail "a temporary file was left behind"
ls -A | grep -q 'checkpoint' && fail "a finished tune left its checkpoint"
# A sweep of 7 sines at 2 delays is 7 lane kinds of 1 scenario each: singletons spread
# over the ranks (simulate prints the metrics of every run).
for ranks in 0 3; do
  run "$ranks" simulate --model model.json --gains gains_0.json --column 10Hz --quiet \
    --reference sweep:from=5,to=500,points=7,amplitude=5e-05 --duration 0.05 > "sweep_$ranks.json" 2> /dev/null ||
    fail "simulate on $ranks ranks exited $?"
done
[ -s sweep_0.json ] || fail "simulate printed nothing"
cmp -s sweep_0.json sweep_3.json || fail "simulate of a sweep on 3 ranks differs from one process"

# Only rank 0 writes: rank 1, told to write elsewhere (MPMD), writes nothing.
"$mpiexec" -n 1 "$bin" tune --model model.json --spec spec.json --out rank0.json --threads 1 --quiet : \
  -n 1 "$bin" tune --model model.json --spec spec.json --out rank1.json --threads 1 --quiet > /dev/null 2>&1 ||
  fail "tune with two output names exited $?"
cmp -s gains_0.json rank0.json || fail "rank 0 did not write its table"
[ -e rank1.json ] && fail "rank 1 wrote a table"

# 2. Bad input seen by one rank only (MPMD: rank 1 reads another spec): exit 2, one
# message naming the file, no output, the previous table untouched.
echo '{"schema": "piezotune.spec"' > broken.json
echo previous > kept.json
"$mpiexec" -n 1 "$bin" tune --model model.json --spec spec.json --out kept.json --threads 1 --quiet : \
  -n 1 "$bin" tune --model model.json --spec broken.json --out kept.json --threads 1 --quiet > out.txt 2> err.txt
status=$?
[ "$status" = 2 ] || fail "bad input on rank 1: exit $status, expected 2"
[ "$(grep -c 'piezotune tune: error: broken.json' err.txt)" = 1 ] || fail "bad input on rank 1: no single message naming broken.json: $(cat err.txt)"
[ "$(cat kept.json)" = previous ] || fail "bad input on rank 1: the previous table was touched"

# The same bad input on every rank: said once, by rank 0.
run 2 tune --model model.json --spec broken.json --out kept.json --threads 1 --quiet > out.txt 2> err.txt
status=$?
[ "$status" = 2 ] || fail "bad input on every rank: exit $status, expected 2"
[ "$(grep -c 'broken.json' err.txt)" = 1 ] || fail "bad input on every rank: not said exactly once: $(cat err.txt)"

# 3. Ranks that read different (valid) inputs: refused at the first batch, exit 2.
sed 's/"seed": 7/"seed": 8/' spec.json > other.json
cmp -s spec.json other.json && fail "other.json is not another spec"
"$mpiexec" -n 1 "$bin" tune --model model.json --spec spec.json --out kept.json --threads 1 --quiet : \
  -n 1 "$bin" tune --model model.json --spec other.json --out kept.json --threads 1 --quiet > out.txt 2> err.txt
status=$?
[ "$status" = 2 ] || fail "different inputs: exit $status, expected 2"
grep -q 'read different inputs' err.txt || fail "different inputs: not named: $(cat err.txt)"
[ "$(cat kept.json)" = previous ] || fail "different inputs: the previous table was touched"

# Ranks with another SIMD lane width group a batch otherwise: refused the same way (AVX2
# and AVX-512 both group 8 lanes; SSE2 groups 2).
if grep -qw avx2 /proc/cpuinfo; then
  "$mpiexec" -n 1 "$bin" tune --model model.json --spec spec.json --out kept.json --threads 1 --quiet : \
    -x PIEZOTUNE_LANES=sse2 -n 1 "$bin" tune --model model.json --spec spec.json --out kept.json --threads 1 --quiet \
    > out.txt 2> err.txt
  status=$?
  [ "$status" = 2 ] || fail "another lane width: exit $status, expected 2"
  grep -q 'lane width' err.txt || fail "another lane width: not named: $(cat err.txt)"
fi

# 4. A rank killed mid-run: a non-zero exit, the previous table untouched, no partial or
# temporary file. The paper spec with ten times its global budget (the paper spec itself
# tunes in about 15 s on 2 ranks here, so a signal at 10 s could land after its columns),
# minutes of work that cases 4 and 5 stop within 10 s.
cp "$src/data/paper_table2.json" .
sed 's/"global_evaluations": 1600,/"global_evaluations": 16000,/' "$src/data/paper_spec.json" > long_spec.json
cmp -s "$src/data/paper_spec.json" long_spec.json && fail "long_spec.json is the paper spec"
marker="$work/killed.json"
echo previous > "$marker"
"$mpiexec" -n 2 "$bin" tune --model model.json --spec long_spec.json --out "$marker" --threads 1 \
  --quiet > out.txt 2> err.txt &
launcher=$!
victim=""
for _ in $(seq 1 100); do
  for pid in $(pgrep -f -- "--out $marker"); do
    if tr '\0' '\n' < "/proc/$pid/environ" 2> /dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=1'; then victim=$pid; fi
  done
  [ -n "$victim" ] && break
  sleep 0.1
done
if [ -z "$victim" ]; then
  fail "rank 1 of the long tune was not found"
  kill "$launcher" 2> /dev/null
else
  sleep 3
  kill -9 "$victim"
fi
wait "$launcher"
status=$?
[ "$status" != 0 ] || fail "a killed rank: exit 0"
[ "$(cat "$marker")" = previous ] || fail "a killed rank: the previous table was touched"
ls -A | grep -q 'killed.partial\|\.killed.json.tmp' && fail "a killed rank: a partial or temporary file was written"

# 5. SIGUSR1 to mpirun: every rank stops at the same evaluation; exit 130, the best table
# so far written once beside the target (.partial), the target untouched.
echo previous > stopped.json
"$mpiexec" -n 2 "$bin" tune --model model.json --spec long_spec.json --out stopped.json --threads 1 \
  --quiet > out.txt 2> err.txt &
launcher=$!
sleep 10  # well into the 1 Hz column
kill -USR1 "$launcher"
wait "$launcher"
status=$?
[ "$status" = 130 ] || fail "SIGUSR1: exit $status, expected 130: $(tail -5 err.txt)"
[ "$(cat stopped.json)" = previous ] || fail "SIGUSR1: the target was touched"
grep -q '"complete": false' stopped.partial.json 2> /dev/null || fail "SIGUSR1: no stopped.partial.json marked incomplete"
[ -s stopped.checkpoint.jsonl ] || fail "SIGUSR1: no checkpoint kept for --resume"

# 6. The checkpoint of a 2-rank run is refused on 1 rank (exit 2, one line naming it), and
# nothing is touched.
cp stopped.checkpoint.jsonl checkpoint_before.jsonl
"$bin" tune --model model.json --spec long_spec.json --out stopped.json --threads 1 --quiet --resume \
  > out.txt 2> err.txt
status=$?
[ "$status" = 2 ] || fail "resume on another rank count: exit $status, expected 2"
grep -q 'stopped.checkpoint.jsonl: /ranks' err.txt || fail "resume on another rank count: not named: $(cat err.txt)"
cmp -s stopped.checkpoint.jsonl checkpoint_before.jsonl || fail "resume on another rank count: the checkpoint changed"
[ "$(cat stopped.json)" = previous ] || fail "resume on another rank count: the target was touched"

if [ "$failures" -gt 0 ]; then
  echo "mpi_test: $failures failure(s)" >&2
  exit 1
fi
echo "mpi_test: all cases pass"
