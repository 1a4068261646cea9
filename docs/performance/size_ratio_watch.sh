#!/bin/bash
# size_ratio_watch.sh OUT MINUTES [DEM_BENCH]: samples the paired size ratio at 1M (size_ratio) on 1 and 2
# threads again and again for MINUTES, each sample with the machine's state beside it (the 15k step's own
# cost, machine_ping_pong); run from the repository root. One row a benchmark: how the ratio moves with the host.
OUT=$1; MIN=$2; B=${3:-build/bench/dem_bench}
echo -e "utc\tping_ns\tbenchmark\tratio\tns_15k\tns_large" > "$OUT"
end=$(( $(date +%s) + 60 * MIN ))
while [ "$(date +%s)" -lt "$end" ]; do
  ping=$($B --benchmark_filter='^machine_ping' 2>/dev/null | grep -o 'round_trip_ns=[0-9.]*' | cut -d= -f2)
  $B --benchmark_filter='^size_ratio/N:1000000/' --benchmark_format=json 2>/dev/null |
    /usr/bin/python3 -c "
import json,sys,time
for b in json.load(sys.stdin)['benchmarks']:
  print(time.strftime('%H:%M:%S', time.gmtime())+'\t$ping\t'+b['name'].split('/iter')[0]+'\t%.3f\t%.2f\t%.2f'%(b['ratio'],b['ns_15k'],b['ns_large']))" >> "$OUT"
done
