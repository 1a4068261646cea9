// The machine's own speeds, to read the step's figures against.
// machine_triad: the streaming bandwidth, a triad a[i] = b[i] + 3 c[i] over
// arrays far beyond the L3, on 1 and 2 threads. It is the ceiling a step that
// streams its particle data from memory cannot pass, so the size sweep's large
// packings can be read against it.
// machine_ping_pong: two threads hand one cache line back and forth, the
// round trip between the two cores the step's threads run on. Every line one
// thread writes and the other reads (the pairs across the threads' cut) waits
// that long, and on these VMs it changes between runs.
// machine_fresh_page: the first write to a page newly mapped, 4 KiB pages
// (huge pages refused), one thread. Every array a step's lists allocate anew
// pays it per page; on these VMs it is about 8 us, a hundred times a page's
// writes, which is why a force-list refresh reuses the list's own arrays.
// machine_syscall: a futex wake with no thread waiting, the system call the
// last thread to reach a libgomp barrier makes (every parallel region's start
// and end has one). On these VMs a system call takes about 1 us.
// machine_fork_join: an empty parallel region on 2 threads, what the step
// pays once to start and end its threads' work, whatever the size.
#include <linux/futex.h>
#include <omp.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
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

// Nanoseconds an event: `seconds` timed over `events_per_pass` events in
// each of the state's passes.
double nsPerEvent(double seconds, double events_per_pass, const benchmark::State& state) {
  return seconds * 1e9 / (events_per_pass * static_cast<double>(state.iterations()));
}

// Skips `name` where the machine has fewer than two cores; true if it may run.
bool hasTwoCores(benchmark::State& state, const char* name) {
  if (omp_get_num_procs() >= 2) return true;
  state.SkipWithError((std::string(name) + " needs two cores").c_str());
  return false;
}

constexpr std::int64_t kHandOvers = 100000;  // round trips a pass

void pingPongBenchmark(benchmark::State& state) {
  if (!hasTwoCores(state, "machine_ping_pong")) return;
  useThreads(2);
  struct alignas(64) Line {
    std::atomic<std::int64_t> token{0};
  };
  Line line;
  double seconds = 0.0;
  for (auto _ : state) {
    line.token.store(0);
    const double start = omp_get_wtime();
#pragma omp parallel num_threads(2)
    {
      // Thread 0 turns 2k into 2k + 1, thread 1 turns 2k + 1 into 2k + 2.
      const std::int64_t me = omp_get_thread_num();
      for (std::int64_t k = 0; k < kHandOvers; ++k) {
        const std::int64_t mine = 2 * k + me;
        while (line.token.load(std::memory_order_acquire) != mine) __builtin_ia32_pause();
        line.token.store(mine + 1, std::memory_order_release);
      }
    }
    seconds += omp_get_wtime() - start;
  }
  state.counters["round_trip_ns"] = nsPerEvent(seconds, static_cast<double>(kHandOvers), state);
}

constexpr std::size_t kFreshBytes = std::size_t{8} << 20;  // a mapping a pass: 2,048 pages
constexpr std::size_t kPage = 4096;

void freshPageBenchmark(benchmark::State& state) {
  double seconds = 0.0;
  for (auto _ : state) {
    void* map = mmap(nullptr, kFreshBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (map == MAP_FAILED) {
      state.SkipWithError("machine_fresh_page: mmap failed");
      return;
    }
    madvise(map, kFreshBytes, MADV_NOHUGEPAGE);
    volatile char* bytes = static_cast<char*>(map);
    const double start = omp_get_wtime();
    for (std::size_t at = 0; at < kFreshBytes; at += kPage) bytes[at] = 1;
    seconds += omp_get_wtime() - start;
    munmap(map, kFreshBytes);
  }
  state.counters["page_ns"] = nsPerEvent(seconds, static_cast<double>(kFreshBytes / kPage), state);
}

constexpr std::int64_t kSyscalls = 100000;  // calls a pass

void syscallBenchmark(benchmark::State& state) {
  int word = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const double start = omp_get_wtime();
    for (std::int64_t k = 0; k < kSyscalls; ++k) syscall(SYS_futex, &word, FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
    seconds += omp_get_wtime() - start;
  }
  state.counters["call_ns"] = nsPerEvent(seconds, static_cast<double>(kSyscalls), state);
}

constexpr std::int64_t kRegions = 20000;  // parallel regions a pass

void forkJoinBenchmark(benchmark::State& state) {
  if (!hasTwoCores(state, "machine_fork_join")) return;
  useThreads(2);
  std::int64_t sink = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const double start = omp_get_wtime();
    for (std::int64_t k = 0; k < kRegions; ++k) {
#pragma omp parallel num_threads(2)
      benchmark::DoNotOptimize(sink);
    }
    seconds += omp_get_wtime() - start;
  }
  state.counters["region_ns"] = nsPerEvent(seconds, static_cast<double>(kRegions), state);
}

}  // namespace

void registerMachineBenchmarks() {
  benchmark::RegisterBenchmark("machine_fork_join/omp:2", forkJoinBenchmark)
      ->Iterations(3)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("machine_syscall", syscallBenchmark)
      ->Iterations(3)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("machine_fresh_page", freshPageBenchmark)
      ->Iterations(5)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("machine_ping_pong/omp:2", pingPongBenchmark)
      ->Iterations(5)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  for (std::int64_t threads : {1, 2})
    benchmark::RegisterBenchmark(("machine_triad/omp:" + std::to_string(threads)).c_str(), triadBenchmark, threads)
        ->Iterations(10)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
