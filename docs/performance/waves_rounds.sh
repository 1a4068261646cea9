#!/bin/bash
# waves_rounds.sh OUT ROUNDS: alternating rounds of two builds (their paths in the case below; edit them).
OUT=$1; R=$2
echo -e "round\tping_ns\tbuild\tbenchmark\tns_per_particle_step" > $OUT
for r in $(seq 1 $R); do
  ping=$(/tmp/before_wave/b/bench/dem_bench --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for v in before_3e2e5b1 now_HEAD; do
    case $v in before_3e2e5b1) B=/tmp/before_wave/b/bench/dem_bench;; *) B=/work/main/build/bench/dem_bench;; esac
    $B --benchmark_filter='^step/N:15000/omp:(1|2)/|^sweep/N:(512000|1000000)/omp:(1|2)/|^sweep_run/N:(128000|512000|1000000)/omp:1/|^sweep/N:128000/omp:1/' --benchmark_format=json 2>/dev/null |
      /usr/bin/python3 -c "
import json,sys
for b in json.load(sys.stdin)['benchmarks']: print('$r\t$ping\t$v\t'+b['name'].split('/iter')[0]+'\t%.3f'%b['ns_per_particle_step'])" >> $OUT
  done
done
