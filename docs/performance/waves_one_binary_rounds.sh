#!/bin/bash
# waves_one_binary_rounds.sh OUT ROUNDS [DEM_BENCH]: alternating rounds of the single steps on the Morton curve
# (sweep), in the layered order (sweep_layered) and in waves (sweep_run) in one binary; run from the repository root.
OUT=$1; R=$2; B=${3:-build/bench/dem_bench}
echo -e "round\tping_ns\tbenchmark\tns_per_particle_step" > $OUT
for r in $(seq 1 $R); do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for f in '^step/N:15000/omp:(1|2)/' '^sweep/N:(512000|1000000)/omp:(1|2)/' '^sweep_layered/N:(512000|1000000)/omp:(1|2)/' '^sweep_run/N:(512000|1000000)/omp:1/'; do
    $B --benchmark_filter="$f" --benchmark_format=json 2>/dev/null |
      /usr/bin/python3 -c "
import json,sys
for b in json.load(sys.stdin)['benchmarks']: print('$r\t$ping\t'+b['name'].split('/iter')[0]+'\t%.3f'%b['ns_per_particle_step'])" >> $OUT
  done
done
