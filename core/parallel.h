// Parallel loops whose results do not depend on the thread count.
//
// Work is cut into blocks of a fixed size (independent of the number of
// threads); each block is always processed by the same code path, and block
// partial results are combined in block order. So a vectorised loop body and
// its scalar remainder see the same elements on 1, 2 or 4 threads, and sums
// are added in one fixed order. No locks or atomics anywhere.
#pragma once

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace dem {

inline constexpr std::size_t kBlockSize = 512;
// The fused step's block beyond kLargeBlocksBeyondParticles (fused_step.h).
// On a Zen 5, blocks of 1024 at every size made the sweep's 1M step 3-6 %
// faster on 1 and 2 threads but the race's 15k and 30k step on 2 threads
// 3.5-6.5 % slower with the cores near; beyond 131,072 only, the 1M step
// 2.5 % and 5.4 % faster, 512k level (docs/performance.md, "The fused
// step's block size"). The bits are the same.
inline constexpr std::size_t kLargeBlockSize = 2 * kBlockSize;
inline constexpr std::size_t kLargeBlocksBeyondParticles = 131072;
// The fused step's block for n particles, large beyond `large_beyond`.
inline std::size_t fusedBlockSize(std::size_t n, std::size_t large_beyond = kLargeBlocksBeyondParticles) {
  return n > large_beyond ? kLargeBlockSize : kBlockSize;
}

inline std::size_t blockCount(std::size_t n) { return (n + kBlockSize - 1) / kBlockSize; }

// Particles per chunk of the particle pass (particle_update.h): small enough
// that their forces stay in L1 between its two loops. The fused step cuts the
// threads' ranges at whole chunks, and the walls' totals are summed per chunk,
// so that neither depends on where the cut lies.
inline constexpr std::size_t kChunkSize = 128;
static_assert(kBlockSize % kChunkSize == 0, "a block holds whole chunks");

inline std::size_t chunkCount(std::size_t n) { return (n + kChunkSize - 1) / kChunkSize; }

// Which thread runs which blocks of a loop that runs every step: one
// contiguous range per thread (a thread keeps its particles' data in its own
// cache from step to step), sized from how fast each thread got through its
// range in the last runs. Threads that share the work unevenly (walls on one
// side of a specimen, a core shared with another machine) so wait less for
// each other. The split decides only where a block runs, never what it
// computes or the order partial results combine in: the bits do not depend on it.
class BlockSplit {
 public:
  // A split learns from the summed times of up to `period` runs at a time,
  // and stays as it is in between: moving the cut costs a run the lines of
  // the blocks that change thread, so a split that follows every run's jitter
  // can lose more than it gains (fused_loop.h). The first periods are
  // shorter, 1, 2, 4, ... runs, so that a new split still learns at once
  // from the first run how far the even split was off.
  explicit BlockSplit(int period = 1) : period_(std::max(period, 1)) {}

  // Thread t's blocks, [first, last), of `blocks` for `threads` threads.
  void range(int t, int threads, std::size_t blocks, std::size_t& first, std::size_t& last) const {
    if (static_cast<int>(cut_.size()) != threads + 1 || blocks_ != blocks) {
      first = blocks * static_cast<std::size_t>(t) / static_cast<std::size_t>(threads);
      last = blocks * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(threads);
      return;
    }
    first = cut_[static_cast<std::size_t>(t)], last = cut_[static_cast<std::size_t>(t) + 1];
  }
  // Thread t took `seconds` for its range (each thread records its own slot).
  void record(int t, double seconds) { seconds_[static_cast<std::size_t>(t)] = seconds; }
  // Before a run on `threads` threads: room for their times.
  void prepare(int threads) {
    if (static_cast<int>(seconds_.size()) != threads) {
      seconds_.assign(static_cast<std::size_t>(threads), 0.0);
      summed_.assign(static_cast<std::size_t>(threads), 0.0);
      summed_runs_ = 0, this_period_ = 1;
    }
  }
  // After the run: at the end of each period, the next split gives each
  // thread blocks in proportion to its speed over the period, blended with
  // the last split so that one slow period does not throw the split about.
  // Out of line: inlined into every loop that splits, its code tipped g++'s
  // inlining of the step's gather (a 3 % slower step at 1M).
  void rebalance(int threads, std::size_t blocks);

 private:
  std::vector<std::size_t> cut_;  // threads + 1 block boundaries, or empty: an even split
  std::size_t blocks_ = 0;        // the block count cut_ was made for
  std::vector<double> seconds_, rate_;
  std::vector<std::size_t> had_;  // the split of the last run
  int period_;
  std::vector<double> summed_;     // [thread]: its seconds so far in this period
  int summed_runs_ = 0;            // runs summed so far in this period
  int this_period_ = 1;            // runs this period sums (doubling up to period_)
  std::size_t summed_blocks_ = 0;  // the block count they ran
};

// Runs the parallel regions opened in its scope on `team` threads: OpenMP's
// setting for the calling thread, put back as it was at the scope's end.
class ScopedTeam {
 public:
  explicit ScopedTeam(int team) : before_(omp_get_max_threads()) {
    if (team != before_) omp_set_num_threads(team);
  }
  ~ScopedTeam() {
    if (omp_get_max_threads() != before_) omp_set_num_threads(before_);
  }
  ScopedTeam(const ScopedTeam&) = delete;
  ScopedTeam& operator=(const ScopedTeam&) = delete;

 private:
  int before_;
};

// A loop the step runs every time: its split between the threads, and room
// for its partial results.
template <class Partial = double>
struct SteadyLoop {
  BlockSplit split;
  std::vector<Partial> partial;
};

// Calls body(begin, end) for every block of [0, n), in parallel.
template <class Body>
void forEachBlock(std::size_t n, Body&& body) {
  const std::ptrdiff_t blocks = static_cast<std::ptrdiff_t>(blockCount(n));
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t b = 0; b < blocks; ++b) {
    const std::size_t begin = static_cast<std::size_t>(b) * kBlockSize;
    body(begin, std::min(n, begin + kBlockSize));
  }
}

// forEachBlock with the blocks split between the threads by `split`, which
// learns from this run for the next.
template <class Body>
void forEachBlock(std::size_t n, BlockSplit& split, Body&& body) {
  const std::size_t blocks = blockCount(n);
  const int threads = omp_get_max_threads();  // the team the next region gets
  split.prepare(threads);
  bool timed = true;
#pragma omp parallel
  {
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const double start = omp_get_wtime();
    std::size_t first = 0, last = 0;
    split.range(t, team, blocks, first, last);
    for (std::size_t b = first; b < last; ++b) body(b * kBlockSize, std::min(n, (b + 1) * kBlockSize));
    if (team == threads) {
      split.record(t, omp_get_wtime() - start);
    } else if (t == 0) {
      timed = false;  // a smaller team than asked for (nested, or limited): no lesson
    }
  }
  if (threads > 1 && timed) split.rebalance(threads, blocks);
}

// Maps each block to a partial value with blockValue(begin, end), then folds
// the partials in block order with combine(acc, partial).
template <class T, class BlockValue, class Combine>
T reduceBlocks(std::size_t n, T init, BlockValue&& blockValue, Combine&& combine) {
  const std::size_t blocks = blockCount(n);
  std::vector<T> partial(blocks, init);
  const std::ptrdiff_t nb = static_cast<std::ptrdiff_t>(blocks);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t b = 0; b < nb; ++b) {
    const std::size_t begin = static_cast<std::size_t>(b) * kBlockSize;
    partial[static_cast<std::size_t>(b)] = blockValue(begin, std::min(n, begin + kBlockSize));
  }
  T acc = init;
  for (const T& p : partial) acc = combine(acc, p);
  return acc;
}

// reduceBlocks with the blocks split between the threads by `split`; the
// partials still fold in block order. `partial` is the caller's, so that a
// loop run every step allocates nothing.
template <class T, class BlockValue, class Combine>
T reduceBlocks(std::size_t n, T init, BlockSplit& split, std::vector<T>& partial, BlockValue&& blockValue,
               Combine&& combine) {
  partial.assign(blockCount(n), init);
  forEachBlock(n, split,
               [&](std::size_t begin, std::size_t end) { partial[begin / kBlockSize] = blockValue(begin, end); });
  T acc = init;
  for (const T& p : partial) acc = combine(acc, p);
  return acc;
}

}  // namespace dem
