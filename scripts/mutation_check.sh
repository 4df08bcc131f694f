#!/usr/bin/env bash
# Mutation check: does the test suite catch plausible one-line bugs?
#
# Copies the repository's files (tracked and untracked-not-ignored, as they are in the
# working tree) to a scratch folder, builds it once, then for each mutation of
# scripts/mutations.tsv: applies it with a literal find/replace (the source text must
# occur exactly once, else the mutation is "not applicable", never silently skipped),
# rebuilds incrementally, runs the test subset below, records caught (and by which test)
# or SURVIVED, and reverts it. Prints a table; exits 1 if any mutation survived or was
# not applicable.
#
# Run by hand or on a schedule, not in every CI run: each mutation is a rebuild plus a
# test run (about 1-4 min each on 2 cores; the first build about 10 min).
#
# Usage: bash scripts/mutation_check.sh [ID ...]        (default: every mutation)
#   PIEZOTUNE_MUTATION_DIR  scratch folder (default ${TMPDIR:-/tmp}/piezotune-mutation);
#                           kept between runs, so a second run rebuilds incrementally
#   PIEZOTUNE_MUTATION_CTEST  extra ctest arguments (default: the subset below)
#
# The test subset: every CTest test except the ones that cannot see a one-line logic
# change and only cost time: the headline (label `headline`, ~30 s of tuning: opt in
# with PIEZOTUNE_MUTATION_CTEST="-L headline" or ""), the browser test, and the
# 10-million-row memory test. The sanitizer and fuzz builds are not part of this build.
# ctest runs with --stop-on-failure, so a caught mutation stops at its first failure.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${PIEZOTUNE_MUTATION_DIR:-${TMPDIR:-/tmp}/piezotune-mutation}"
list="$repo/scripts/mutations.tsv"
ctest_args="${PIEZOTUNE_MUTATION_CTEST--LE headline -E report_browser_test|LargeFileTest}"
jobs="$(nproc)"

mkdir -p "$work/src"
src="$work/src"
# The tree as it is (tracked and new files). A file is copied only if its content differs
# from the scratch copy, and then gets a fresh mtime: so a rerun is incremental, and a
# file changed in the repository is always rebuilt (its own mtime may be older than the
# scratch build's objects).
(cd "$repo" && git ls-files -z --cached --others --exclude-standard) |
  while IFS= read -r -d '' f; do
    [ -f "$repo/$f" ] || continue
    if ! cmp -s "$repo/$f" "$src/$f"; then
      mkdir -p "$(dirname "$src/$f")"
      cp "$repo/$f" "$src/$f"
      chmod --reference="$repo/$f" "$src/$f"
    fi
  done
build="$work/build"
log="$work/logs"
mkdir -p "$log"

echo "mutation_check: building $src in $build" >&2
cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPIEZOTUNE_WARNINGS_AS_ERRORS=ON \
  -DPIEZOTUNE_BUILD_TESTS=ON -DPIEZOTUNE_BUILD_PYTHON=ON > "$log/configure.txt"
if ! nice cmake --build "$build" -j "$jobs" > "$log/build.txt" 2>&1; then
  echo "mutation_check: the unmutated tree does not build, see $log/build.txt" >&2
  exit 2
fi
# The unmutated suite must pass, or nothing below means anything.
# shellcheck disable=SC2086
if ! nice ctest --test-dir "$build" -j "$jobs" --timeout 600 $ctest_args > "$log/baseline.txt" 2>&1; then
  echo "mutation_check: the unmutated suite fails, see $log/baseline.txt" >&2
  exit 2
fi

# apply FILE ID: literal replacement of field 4 by field 5 of mutation ID; exit 3 if the
# text is not there exactly once.
apply() {
  python3 - "$list" "$1" "$src" <<'PY'
import sys
path, wanted, src = sys.argv[1:4]
for line in open(path, encoding="utf-8"):
    if line.startswith("#") or not line.strip():
        continue
    mid, area, file, old, new = line.rstrip("\n").split("\t")
    if mid != wanted:
        continue
    text = open(f"{src}/{file}", encoding="utf-8").read()
    count = text.count(old)
    if count != 1:
        print(f"{file}: source text found {count} times, expected once: {old}", file=sys.stderr)
        sys.exit(3)
    open(f"{src}/{file}", "w", encoding="utf-8").write(text.replace(old, new))
    sys.exit(0)
print(f"no mutation {wanted}", file=sys.stderr)
sys.exit(4)
PY
}

mapfile -t all < <(grep -v '^#' "$list" | grep -v '^[[:space:]]*$' | cut -f1)
if [ "$#" -gt 0 ]; then ids=("$@"); else ids=("${all[@]}"); fi

results=()
bad=0
for id in "${ids[@]}"; do
  line="$(grep -P "^\Q$id\E\t" "$list" || true)"
  if [ -z "$line" ]; then
    echo "mutation_check: unknown mutation $id" >&2
    exit 2
  fi
  area="$(cut -f2 <<<"$line")"
  file="$(cut -f3 <<<"$line")"
  cp -p "$src/$file" "$work/original"
  start=$(date +%s)
  echo "mutation_check: $id ($file)" >&2
  if ! apply "$id" 2> "$log/$id.apply.txt"; then
    outcome="NOT APPLICABLE"
    by="$(head -c 120 "$log/$id.apply.txt")"
    bad=1
  elif ! nice cmake --build "$build" -j "$jobs" > "$log/$id.build.txt" 2>&1; then
    outcome="caught"
    by="(does not compile)"
  else
    # shellcheck disable=SC2086
    if nice ctest --test-dir "$build" -j "$jobs" --timeout 600 --stop-on-failure $ctest_args \
        > "$log/$id.ctest.txt" 2>&1; then
      outcome="SURVIVED"
      by="-"
      bad=1
    else
      outcome="caught"
      by="$(sed -n '/The following tests FAILED:/,$p' "$log/$id.ctest.txt" | grep -E '^[[:space:]]+[0-9]+ - ' |
            sed -E 's/^[[:space:]]+[0-9]+ - ([^ ]+).*/\1/' | head -3 | paste -sd, -)"
      [ -n "$by" ] || by="(ctest failed, see $log/$id.ctest.txt)"
    fi
  fi
  # Revert: the original bytes, with a fresh mtime so the next build recompiles it.
  cp "$work/original" "$src/$file"
  touch "$src/$file"
  results+=("$(printf '%-22s %-15s %-15s %5ss  %s' "$id" "$area" "$outcome" "$(( $(date +%s) - start ))" "$by")")
  echo "mutation_check: $id: $outcome $by" >&2
done

printf '%-22s %-15s %-15s %6s  %s\n' mutation area result time "caught by (first failing tests)"
printf '%s\n' "${results[@]}"
survived=$(printf '%s\n' "${results[@]}" | grep -c "SURVIVED" || true)
echo "${#results[@]} mutations, $survived survived (logs: $log)"
exit "$bad"
