#!/bin/bash
# rounds2.sh OUT ROUNDS BENCH: alternating rounds; single steps on the Morton curve (sweep), in the layered
# order (sweep_layered) and waves of 2 and 3 steps (sweep_run, DEM_WAVE_STEPS) on 1 and 2 threads; medians of 3
OUT=$1; R=$2; B=$3
echo -e "round\tping_ns\ttriad1_GBs\twave_steps\tbenchmark\tns_per_particle_step" > $OUT
for r in $(seq 1 $R); do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  triad=$($B --benchmark_filter='^machine_triad/omp:1' 2>/dev/null | grep -o 'bytes_per_s=[0-9.]*' | cut -d= -f2)
  for spec in "3 ^step/N:15000/omp:(1|2)/" "3 ^sweep/N:(512000|1000000)/omp:(1|2)/" "3 ^sweep_layered/N:(512000|1000000)/omp:(1|2)/" "2 ^sweep_run/N:(512000|1000000)/omp:(1|2)/" "3 ^sweep_run/N:(512000|1000000)/omp:(1|2)/"; do
    k=${spec%% *}; f=${spec#* }
    DEM_WAVE_STEPS=$k $B --benchmark_filter="$f" --benchmark_repetitions=3 --benchmark_format=json 2>/dev/null |
      /usr/bin/python3 -c "
import json,sys
for b in json.load(sys.stdin)['benchmarks']:
  if b.get('aggregate_name')=='median': print('$r\t$ping\t$triad\t$k\t'+b['run_name'].split('/iter')[0]+'\t%.3f'%b['ns_per_particle_step'])" >> $OUT
  done
done
