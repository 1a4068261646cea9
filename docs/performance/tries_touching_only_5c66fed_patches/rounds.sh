#!/bin/bash
# Alternating rounds of the scratch build's step benchmarks: as built (refreshes), no refreshes, and only the pairs touching at the first list (no refreshes)
# usage: rounds.sh OUT_DIR ROUNDS [BENCH]  (BENCH: the patched build's dem_bench, default /tmp/boundb/bench/dem_bench)
OUT=$1; B=${3:-/tmp/boundb/bench/dem_bench}; mkdir -p "$OUT"
for r in $(seq 1 $2); do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for v in refreshes no_refresh touching_only; do
    case $v in refreshes) E="";; no_refresh) E="DEM_NO_REFRESH=1";; touching_only) E="DEM_NO_REFRESH=1 DEM_GAP=0.00001";; esac
    env $E $B --benchmark_filter='^step/N:(15000|30000)/omp:(1|2)/' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_format=json > "$OUT"/r${r}_$v.json 2>/dev/null
    echo "round $r ping $ping $v done"
  done
done
