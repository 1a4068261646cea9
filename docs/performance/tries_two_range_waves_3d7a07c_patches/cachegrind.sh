#!/bin/bash
# cachegrind.sh BENCH: simulated cache misses (callgrind --cache-sim: D1 48 KiB 12-way, LL 32 MiB 16-way, and
# 16 MiB for the waves, a thread's half of the L3) inside System::step (single steps) or System::run (waves) of the
# 1M sweep packing on one thread; BENCH is an x86-64-v3 build (valgrind does not decode AVX-512) of the patched tree:
#   cmake -S /tmp/w2 -B /tmp/w2/bv3 -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEM_NATIVE=OFF \
#     -DCMAKE_CXX_FLAGS=-march=x86-64-v3 -DDEM_BUILD_TESTS=OFF -DDEM_BUILD_BENCH=ON && ninja -C /tmp/w2/bv3 bench/dem_bench
B=$1
run() { # name filter toggle LL_bytes
  valgrind --tool=callgrind --cache-sim=yes --D1=49152,12,64 --I1=32768,8,64 --LL=$4,16,64 \
    --toggle-collect="$3" --callgrind-out-file=/tmp/cg.$1.out $B --benchmark_filter="$2" > /tmp/cg.$1.log 2>&1
  echo "$1 $(callgrind_annotate /tmp/cg.$1.out 2>/dev/null | grep -m1 'PROGRAM TOTALS')"
}
run morton '^sweep/N:1000000/omp:1/' 'dem::System::step()' 33554432
run layered '^sweep_layered/N:1000000/omp:1/' 'dem::System::step()' 33554432
DEM_WAVE_STEPS=3 run waves3 '^sweep_run/N:1000000/omp:1/' 'dem::System::run(unsigned long)' 33554432
DEM_WAVE_STEPS=3 run waves3_16M '^sweep_run/N:1000000/omp:1/' 'dem::System::run(unsigned long)' 16777216
DEM_WAVE_STEPS=2 run waves2_16M '^sweep_run/N:1000000/omp:1/' 'dem::System::run(unsigned long)' 16777216
