#!/bin/bash
# (the build of 5c66fed with apart_region_scratch.patch applied)
# usage: rounds_split.sh OUT_DIR ROUNDS [BENCH]: alternating rounds of the suite's step at 15k and 30k on 1 and 2 threads,
# no refreshes in every variant: the usual lists; only the touching pairs and wall entries (DEM_GAP); only the touching
# pairs, the wall list as usual (DEM_PAIR_GAP); the pairs apart checked apart (DEM_APART=2, right on 1 thread only).
# Writes one JSON a round and variant and OUT_DIR/pings.tsv (machine_ping_pong before each round).
OUT=$1; B=${3:-/tmp/boundb/bench/dem_bench}; mkdir -p "$OUT"
for r in $(seq 1 $2); do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  echo -e "$r\t$ping\t$(date -u +%H:%M:%S)" >> "$OUT"/pings.tsv
  for v in usual touching_pairs_and_walls touching_pairs apart_checked; do
    case $v in usual) E="";; touching_pairs_and_walls) E="DEM_GAP=0.00001";; touching_pairs) E="DEM_PAIR_GAP=0.00001";; apart_checked) E="DEM_APART=2";; esac
    env DEM_NO_REFRESH=1 $E $B --benchmark_filter='^step/N:(15000|30000)/omp:(1|2)/' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_format=json > "$OUT"/r${r}_$v.json 2>/dev/null
  done
done
