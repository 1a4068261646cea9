#!/bin/bash
# (the build of 5c66fed with apart_region_scratch.patch applied)
# usage: rounds_apart.sh OUT_DIR ROUNDS [BENCH]: alternating rounds of the suite's 1-thread step at 15k and 30k: no refreshes, the pairs apart checked apart (DEM_APART=2), only the touching pairs
OUT=$1; B=${3:-/tmp/boundb/bench/dem_bench}; mkdir -p "$OUT"
for r in $(seq 1 $2); do
  for v in no_refresh apart_checked touching_only; do
    case $v in no_refresh) E="DEM_NO_REFRESH=1";; apart_checked) E="DEM_NO_REFRESH=1 DEM_APART=2";; touching_only) E="DEM_NO_REFRESH=1 DEM_GAP=0.00001";; esac
    env $E $B --benchmark_filter='^step/N:(15000|30000)/omp:1/' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_format=json > "$OUT"/r${r}_$v.json 2>/dev/null
  done
done
