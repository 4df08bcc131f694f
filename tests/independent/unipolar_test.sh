#!/usr/bin/env bash
# The shipped unipolar spec (data/paper_spec_unipolar.json: a 0-10 V amplifier) tunes to a
# table, and the independent checker (scripts/independent_check/closed_loop.py, numpy,
# its own plant and controller) finds that table's commands inside [0, 10] V on every run
# of the nominal plant and the feasible box corners, noise and delays 0 and 1 included,
# with every column meeting its error target.
# Usage: unipolar_test.sh PIEZOTUNE_BINARY PYTHON_WITH_NUMPY SOURCE_DIR WORK_DIR
set -euo pipefail
bin="$1" python="$2" src="$3" work="$4"
rm -rf "$work"
mkdir -p "$work"
"$bin" tune --spec "$src/data/paper_spec_unipolar.json" --model "$src/data/paper_model.json" \
  --out "$work/gains.json" > "$work/tune.log"
grep -q '"saturation": \[' "$work/gains.json" || { echo "the table does not carry the range"; exit 1; }
cd "$src/scripts/independent_check"
"$python" closed_loop.py --model "$src/data/paper_model.json" --gains "$work/gains.json" \
  --spec "$src/data/paper_spec_unipolar.json" --noise 1 --check --json "$work/check.json" | tail -n 4
