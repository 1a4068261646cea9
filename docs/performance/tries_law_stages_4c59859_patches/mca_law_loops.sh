#!/bin/bash
# usage: mca_law_loops.sh CORE_DIR [MCPU [EXTRA_FLAGS]]
# Compiles mca_law_loops.cpp against CORE_DIR's headers for MCPU (default
# znver3) with the engine's Release flags, and prints llvm-mca's cycles per
# iteration (4 pairs at AVX2's width) for every vector loop of 10 instructions
# or more: in chunkForces' order, the geometry, the history's rotation, the
# force (or its stages); the others are remainders and copies.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
core=$1; mcpu=${2:-znver3}; extra=${3:-}
tmp=$(mktemp -d)
g++ -std=c++20 -DEIGEN_DONT_VECTORIZE -O3 -DNDEBUG -march="$mcpu" -fno-math-errno -fno-trapping-math -fopenmp $extra \
  -I"$core" -isystem /usr/include/eigen3 -S "$here/mca_law_loops.cpp" -o "$tmp/k.s"
# Each loop: from a label to the jne back to it.
awk -v dir="$tmp" '
  /^\.L[0-9]+:/ { label = substr($1, 1, length($1) - 1); body = ""; next }
  label != "" && $1 == "jne" && $2 == label { n++; f = dir "/loop" n ".s"; printf "%s", body > f; close(f); label = ""; next }
  label != "" && $1 !~ /^\./ { body = body $0 "\n" }' "$tmp/k.s"
for f in "$tmp"/loop*.s; do
  grep -q "ymm" "$f" || continue
  [ "$(wc -l < "$f")" -ge 10 ] || continue
  cycles=$(llvm-mca -mcpu="$mcpu" -iterations=300 "$f" 2>/dev/null | awk '/Total Cycles/ {print $3}')
  printf '%s: %d instructions, %.1f cycles an iteration\n' "$(basename "$f")" "$(wc -l < "$f")" "$(echo "$cycles / 300" | bc -l)"
done
rm -rf "$tmp"
