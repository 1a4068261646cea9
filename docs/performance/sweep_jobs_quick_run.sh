#!/bin/bash
# sweep_jobs_quick_run.sh OUT ROUNDS [DEM]: rounds of three sweeps of four particle frictions
# (0.3, 0.4, 0.475, 0.55) on cases/quick/{cdss,sdss,triaxial}_quick.toml, each run as
# `dem sweep --threads 2`, `--jobs 2` (one thread each) and `--threads 1`, from empty folders;
# wall seconds from start to summary, and machine_ping_pong's round trip before each round.
# Run from the repository's root.
OUT=$1; ROUNDS=$2; DEM=${3:-build/protocols/dem}; W=$(mktemp -d)
for c in cdss sdss triaxial; do
  printf '[sweep]\nname = "%s_friction"\ncase = "%s"\n[grid]\n"material.friction" = [0.3, 0.4, 0.475, 0.55]\n' \
    "$c" "$PWD/cases/quick/${c}_quick.toml" > $W/$c.toml
done
echo -e "round\tping_ns\tsweep\tconfig\twall_s\tfinished" > $OUT
for r in $(seq 1 $ROUNDS); do
  ping=$(build/bench/dem_bench --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  for c in cdss sdss triaxial; do
    for cfg in t2 j2 t1; do
      case $cfg in t2) opt="--threads 2";; j2) opt="--jobs 2";; t1) opt="--threads 1";; esac
      d=$W/out_${c}_$cfg; rm -rf $d
      t0=$(date +%s.%N); $DEM sweep $W/$c.toml --out $d $opt > /dev/null 2> $W/last.log; t1=$(date +%s.%N)
      fin=$(grep -c ": finished in" $W/last.log)
      echo -e "$r\t$ping\t$c\t$cfg\t$(echo "$t1 - $t0" | bc)\t$fin" >> $OUT
    done
  done
done
rm -rf $W
