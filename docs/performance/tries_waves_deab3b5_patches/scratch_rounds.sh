#!/bin/bash
# rounds.sh OUT ROUNDS: alternating rounds of the K-step sweep scratch build's variants
OUT=$1; R=$2; B=/tmp/dbl/b/bench/dem_bench
echo -e "round\tping_ns\tvariant\tbenchmark\tns_per_particle_step" > $OUT
for r in $(seq 1 $R); do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for v in morton slabs_k1 slabs_k2 slabs_k3 slabs_k4; do
    case $v in morton) e="DEM_DOUBLE=0";; slabs_k1) e="DEM_SLAB_BITS=0 DEM_DOUBLE=0";; slabs_k2) e="DEM_SLAB_BITS=0 DEM_DOUBLE=2";;
      slabs_k3) e="DEM_SLAB_BITS=0 DEM_DOUBLE=3";; slabs_k4) e="DEM_SLAB_BITS=0 DEM_DOUBLE=4";; esac
    env $e $B --benchmark_filter='^step/N:15000/omp:1/|^sweep/N:(32000|512000|1000000)/omp:1/' --benchmark_format=json 2>/dev/null |
      /usr/bin/python3 -c "
import json,sys
for b in json.load(sys.stdin)['benchmarks']: print('$r\t$ping\t$v\t'+b['name'].split('/iter')[0]+'\t%.3f'%b['ns_per_particle_step'])" >> $OUT
  done
done
