#!/bin/bash
# cyclic_shear_one_build.sh OUT ROUNDS: cdss_medium_010's shear from its stored specimen (/tmp/cyc/store, prepared by one run of the case with a build of the same engine state version), 50 s a run on 2 threads, the last progress line's rate
cd /work/main; OUT=$1
echo -e "round\tping_ns\tbuild\tsteps_per_s_last\tstart_utc" > $OUT
for r in $(seq 1 $2); do
  ping=$(build/bench/dem_bench --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  t=$(date -u +%H:%M:%S)
  rm -rf /tmp/cyc/run; timeout 50 build/protocols/dem run cases/paper/cdss_medium_010.toml --out /tmp/cyc/run --specimens /tmp/cyc/store --threads 2 > /tmp/cyc/run.log 2>&1
  rate=$(grep "^shear:" /tmp/cyc/run.log | tail -1 | grep -o "[0-9]* steps/s" | cut -d' ' -f1)
  echo -e "$r\t$ping\t$(git rev-parse --short HEAD)\t$rate\t$t" >> $OUT
done
