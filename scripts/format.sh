#!/usr/bin/env bash
# Lays out the C and C++ sources with the repository's .clang-format (clang-format 14, as
# Debian 12 ships it). Usage: bash scripts/format.sh          (rewrites the files)
#                             bash scripts/format.sh --check  (changes nothing; fails, naming
#                                                              each file, if one is not laid out)
set -euo pipefail
cd "$(dirname "$0")/.."
format="$(command -v clang-format-14 || command -v clang-format)"
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.c')
if [ "${1:-}" = --check ]; then
  "$format" --dry-run --Werror "${files[@]}"
  echo "format: ${#files[@]} files laid out as .clang-format says" >&2
else
  "$format" -i "${files[@]}"
fi
