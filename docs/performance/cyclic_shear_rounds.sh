#!/bin/bash
# rounds.sh OUT ROUNDS: cdss_medium_010's shear from its stored specimen, 50 s a run, the two builds alternating
# Each build needs its own store, prepared first by one run of the case with that build (the engine state version is in the key).
cd /work/main; OUT=$1
echo -e "round\tping_ns\tbuild\tsteps_per_s_last" > $OUT
for r in $(seq 1 $2); do
  ping=$(build/bench/dem_bench --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for v in deab3b5 HEAD; do
    case $v in deab3b5) D=/tmp/pre_order/b/protocols/dem; S=/tmp/cyc/store_old;; HEAD) D=build/protocols/dem; S=/tmp/cyc/store_new;; esac
    rm -rf /tmp/cyc/run; timeout 50 $D run cases/paper/cdss_medium_010.toml --out /tmp/cyc/run --specimens $S --threads 2 > /tmp/cyc/run.log 2>&1
    rate=$(grep "^shear:" /tmp/cyc/run.log | tail -1 | grep -o "[0-9]* steps/s" | cut -d' ' -f1)
    echo -e "$r\t$ping\t$v\t$rate" >> $OUT
  done
done
