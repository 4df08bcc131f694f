#!/usr/bin/env bash
# The lane kernels are compiled with -mavx2 / -mavx512f. Any weak (inline) symbol they
# emit that the baseline code also emits could be the copy the linker keeps, and would
# then run AVX instructions on a CPU without them (src/sim/lanes_group.hpp). So every
# weak symbol of a kernel object must name that kernel's instruction set.
# Usage: lane_symbols_test.sh OBJECT...   (the core library's objects; the kernels are picked)
set -euo pipefail
checked=0
for object in "$@"; do
  case "$object" in
    *lanes_avx512.cpp.o) isa="xsimd::avx512f" ;;
    *lanes_avx2.cpp.o) isa="xsimd::avx2" ;;
    *) continue ;;
  esac
  checked=$((checked + 1))
  foreign=$(nm -C "$object" | awk '$2 == "W" || $2 == "V" || $2 == "u" { $1 = ""; $2 = ""; print }' |
            grep -v -F "$isa" | grep -v -F "DW.ref.__gxx_personality_v0" || true)
  if [ -n "$foreign" ]; then
    echo "FAIL: $object emits weak symbols that do not name $isa:" >&2
    echo "$foreign" >&2
    exit 1
  fi
  echo "ok: $object ($isa)"
done
if [ "$checked" -eq 0 ]; then
  echo "FAIL: no lane kernel object among the arguments" >&2
  exit 1
fi
