#!/usr/bin/env bash
# The results tables of README.md and docs/results.md, from the files the main job just
# wrote (scripts/main_job.sh; scripts/run.sh calls both).
# Usage: bash scripts/results.sh OUT            writes OUT/results.md, says whether the
#                                               committed tables match it
#        bash scripts/results.sh OUT --check    the same, exit 1 naming each differing line
#        bash scripts/results.sh OUT --update   rewrites the committed tables from OUT
set -euo pipefail
exec /usr/bin/python3 "$(dirname "$0")/results.py" "$@"
