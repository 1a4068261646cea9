// SCRATCH: two large systems, A plain and B a variant (DEM_AB_B, a comma
// list of: dropG, someM, fwdG, fakeG, nocopy, skipa, ftz, farpf), stepped in
// turn (A, B, A, B each iteration); `ratio` the median of B's step over A's.
#include <xmmintrin.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_registry.h"
#include "bench_support.h"
#include "scratch_variant.h"

namespace dem::bench {
namespace {

scratch::Variant parse(const std::string& spec) {
  scratch::Variant v;
  std::size_t at = 0;
  while (at < spec.size()) {
    std::size_t end = spec.find(',', at);
    if (end == std::string::npos) end = spec.size();
    const std::string item = spec.substr(at, end - at);
    const auto num = [&](std::size_t skip) { return static_cast<std::size_t>(std::atol(item.c_str() + skip)); };
    if (item.rfind("drop", 0) == 0) v.drop_far = num(4);
    else if (item.rfind("some", 0) == 0) v.drop_some = num(4);
    else if (item.rfind("fwd", 0) == 0) v.far = num(3);
    else if (item.rfind("fake", 0) == 0) v.fake = num(4);
    else if (item == "nocopy") v.nocopy = true;
    else if (item == "ftz") v.ftz = true;
    else if (item == "skipa") v.skip_a = true;
    else if (item == "farpf") v.far_prefetch = true;
    at = end + 1;
  }
  return v;
}

double medianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void abBenchmark(benchmark::State& state, std::int64_t large, std::int64_t threads) {
  useThreads(threads);
  const char* spec = std::getenv("DEM_AB_B");
  const scratch::Variant plain, variant = parse(spec ? spec : "");
  scratch::g = plain;
  System a = warmedUpSystem(sweepPacking(large), 0);
  scratch::g = variant;
  System b = warmedUpSystem(sweepPacking(large), 0);
  const double n = static_cast<double>(a.particles().size());
  std::vector<double> ratios, na, nb;
  const auto updates = [&] { return a.refreshCount() + a.rebuildCount() + b.refreshCount() + b.rebuildCount(); };
  scratch::g = plain, a.step();
  scratch::g = variant, b.step();
  for (auto _ : state) {
    const auto before = updates();
    scratch::g = plain;
    const double ta = secondsOf([&] { a.step(); });
    scratch::g = variant;
    const unsigned csr = _mm_getcsr();
    if (variant.ftz) _mm_setcsr(csr | 0x8040);
    const double tb = secondsOf([&] { b.step(); });
    _mm_setcsr(csr);
    scratch::g = plain;
    const double ta2 = secondsOf([&] { a.step(); });
    scratch::g = variant;
    if (variant.ftz) _mm_setcsr(csr | 0x8040);
    const double tb2 = secondsOf([&] { b.step(); });
    _mm_setcsr(csr);
    if (updates() != before) continue;
    na.push_back(1e9 * (ta + ta2) / (2 * n)), nb.push_back(1e9 * (tb + tb2) / (2 * n));
    ratios.push_back(nb.back() / na.back());
  }
  scratch::g = plain;
  if (ratios.empty()) return state.SkipWithError("no clean iteration");
  state.counters["ratio"] = medianOf(ratios);
  state.counters["ns_a"] = medianOf(na);
  state.counters["ns_b"] = medianOf(nb);
  state.counters["used"] = static_cast<double>(ratios.size());
  state.counters["pairs_a"] = static_cast<double>(a.pairs().size()) / n;
  state.counters["pairs_b"] = static_cast<double>(b.pairs().size()) / n;
}

}  // namespace

void registerScratchAbBenchmarks() {
  for (std::int64_t n : {128000, 1000000})
    for (std::int64_t threads : {1, 2})
      benchmark::RegisterBenchmark(("ab_scratch/N:" + std::to_string(n) + "/omp:" + std::to_string(threads)).c_str(),
                                   abBenchmark, n, threads)
          ->Iterations(60)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
}

}  // namespace dem::bench
