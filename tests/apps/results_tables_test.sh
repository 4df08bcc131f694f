#!/usr/bin/env bash
# The committed results tables (README.md "Results", docs/results.md) are what the main
# job gives: run its steps (scripts/main_job.sh) with this build's binary into a fresh
# folder, then scripts/results.sh --check compares every table line, so every number to
# the digits it shows. And the check can fail: a copy of the pages with one digit of the
# headline edited by hand is refused, naming the page and the line.
# Usage: results_tables_test.sh PIEZOTUNE_BINARY WORK_FOLDER
set -euo pipefail
source_dir="$(cd "$(dirname "$0")/../.." && pwd)"
bin=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
bash "$source_dir/scripts/main_job.sh" "$bin" "$work/out" > "$work/main_job.log" 2>&1 ||
  { tail -40 "$work/main_job.log"; echo "results_tables: the main job failed" >&2; exit 1; }
bash "$source_dir/scripts/results.sh" "$work/out" --check

# A hand edit: the first number of the first data row of the headline, one digit changed.
mkdir -p "$work/edited/docs"
cp "$source_dir/README.md" "$work/edited/README.md"
cp "$source_dir/docs/results.md" "$work/edited/docs/results.md"
row=$(grep -n -m1 -A3 'results:headline begin' "$work/edited/README.md" | tail -1 | cut -d- -f1)
sed -i -E "${row}s/\| ([0-9])\.([0-9]+) % \|/| 9.\2 % |/; ${row}s/\| 9\.9/| 8.9/" "$work/edited/README.md"
if cmp -s "$source_dir/README.md" "$work/edited/README.md"; then
  echo "results_tables: could not edit a number of the headline table" >&2
  exit 1
fi
status=0
bash "$source_dir/scripts/results.sh" "$work/out" --check --root "$work/edited" \
  2> "$work/edited.err" || status=$?
if [ "$status" -ne 1 ] || ! grep -q "README.md, table 'headline', line 3" "$work/edited.err"; then
  echo "results_tables: a hand-edited number was not refused (exit $status):" >&2
  cat "$work/edited.err" >&2
  exit 1
fi
echo "results_tables: the committed tables are this run's, and an edited number is refused"
