// The machine's own streaming bandwidth: a triad a[i] = b[i] + 3 c[i] over
// arrays far beyond the L3, on 1 and 2 threads. It is the ceiling a step that
// streams its particle data from memory cannot pass, so the size sweep's large
// packings can be read against it.
#include <omp.h>

#include <string>
#include <vector>

#include "aligned_vector.h"
#include "bench_registry.h"
#include "bench_support.h"

namespace dem::bench {
namespace {

constexpr std::size_t kTriadLength = std::size_t{64} << 20;  // doubles per array: 512 MiB each

void triadBenchmark(benchmark::State& state, std::int64_t threads) {
  useThreads(threads);
  AlignedVector<double> a(kTriadLength, 0.0), b(kTriadLength, 1.0), c(kTriadLength, 2.0);
  double* out = a.data();
  const double* x = b.data();
  const double* y = c.data();
  const auto n = static_cast<std::int64_t>(kTriadLength);
  for (auto _ : state) {
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) out[i] = x[i] + 3.0 * y[i];
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  // Two arrays read and one written a pass; the write's read-for-ownership is
  // traffic too but is not counted, as STREAM does not count it.
  const double bytes = 3.0 * sizeof(double) * static_cast<double>(n) * static_cast<double>(state.iterations());
  state.counters["bytes_per_s"] = benchmark::Counter(bytes, benchmark::Counter::kIsRate);
}

}  // namespace

void registerMachineBenchmarks() {
  for (std::int64_t threads : {1, 2})
    benchmark::RegisterBenchmark(("machine_triad/omp:" + std::to_string(threads)).c_str(), triadBenchmark, threads)
        ->Iterations(10)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
