#!/bin/bash
# cyc_rounds.sh OUT ROUNDS: cdss_medium_010's shear from one stored specimen (/tmp/cyc/store, prepared
# by the native build of 666dab2), 50 s a run on 2 threads, AVX2 builds of 4c59859 and a5fae7d alternating.
cd /work/main; OUT=$1
echo -e "round\tping_ns\tbuild\tsteps_per_s_last" > $OUT
for r in $(seq 1 $2); do
  ping=$(build/bench/dem_bench --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for v in 4c59859_znver3 a5fae7d_znver3; do
    case $v in 4c59859_znver3) D=/tmp/bz3_old/protocols/dem;; a5fae7d_znver3) D=/tmp/bz3_main/protocols/dem;; esac
    rm -rf /tmp/cyc/run; timeout 50 $D run cases/paper/cdss_medium_010.toml --out /tmp/cyc/run --specimens /tmp/cyc/store --threads 2 > /tmp/cyc/run.log 2>&1
    rate=$(grep "^shear:" /tmp/cyc/run.log | tail -1 | grep -o "[0-9]* steps/s" | cut -d' ' -f1)
    echo -e "$r\t$ping\t$v\t$rate" >> $OUT
  done
done
