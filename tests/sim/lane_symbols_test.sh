#!/usr/bin/env bash
# The lane kernels are compiled with -mavx2 / -mavx512f. An inline function (a weak code
# symbol) that a kernel object emits and another object emits too may be the copy the
# linker keeps, and would then run AVX instructions on a CPU without them
# (include/piezotune/internal/sim/lanes_group.hpp). So every weak code symbol of a kernel object must
#  1. name an xsimd architecture that only that kernel is compiled for (AVX-512: avx512*;
#     AVX2: avx2 and the SSE3-SSE4.2 levels it is built on; never sse2, the baseline's), and
#  2. be emitted by no other object of the library.
# Weak data (typeinfo that UBSan emits for function types) is not code and is not checked.
# Usage: lane_symbols_test.sh OBJECT...   (the core library's objects; the kernels are picked)
set -euo pipefail
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
weak_code() { nm -C "$1" | awk '$2 == "W" { $1 = ""; $2 = ""; sub(/^ +/, ""); print }' | sort -u; }
kernels=()
for object in "$@"; do
  case "$object" in
    *lanes_avx512.cpp.o | *lanes_avx2.cpp.o) kernels+=("$object") ;;
    *) weak_code "$object" >> "$tmp/others" ;;
  esac
done
touch "$tmp/others"
if [ "${#kernels[@]}" -eq 0 ]; then
  echo "FAIL: no lane kernel object among the arguments" >&2
  exit 1
fi
status=0
for object in "${kernels[@]}"; do
  case "$object" in
    *lanes_avx512.cpp.o) own='xsimd::avx512(f|cd|dq|bw|vl)?[,>]' ;;
    *) own='xsimd::(avx2|avx|sse4_2|sse4_1|ssse3|sse3)[,>]' ;;
  esac
  weak_code "$object" > "$tmp/this"
  for other in "${kernels[@]}"; do
    [ "$other" = "$object" ] || weak_code "$other" >> "$tmp/others_of_this"
  done
  touch "$tmp/others_of_this"
  foreign=$(grep -v -E "$own" "$tmp/this" || true)
  shared=$(sort -u "$tmp/others" "$tmp/others_of_this" | comm -12 "$tmp/this" - || true)
  rm -f "$tmp/others_of_this"
  if [ -n "$foreign" ]; then
    echo "FAIL: $object emits weak code that names no architecture of its own ($own):" >&2
    echo "$foreign" >&2
    status=1
  fi
  if [ -n "$shared" ]; then
    echo "FAIL: $object emits weak code that other objects emit too:" >&2
    echo "$shared" >&2
    status=1
  fi
  [ -n "$foreign$shared" ] || echo "ok: $object ($(wc -l < "$tmp/this") weak code symbols, all its own)"
done
exit "$status"
