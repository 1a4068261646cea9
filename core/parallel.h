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

inline std::size_t blockCount(std::size_t n) { return (n + kBlockSize - 1) / kBlockSize; }

// Which thread runs which blocks of a loop that runs every step: one
// contiguous range per thread (a thread keeps its particles' data in its own
// cache from step to step), sized from how fast each thread got through its
// range last time. Threads that share the work unevenly (walls on one side of
// a specimen, a core shared with another machine) so wait less for each other.
// The split decides only where a block runs, never what it computes or the
// order partial results combine in: the bits do not depend on it.
class BlockSplit {
 public:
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
    if (static_cast<int>(seconds_.size()) != threads) seconds_.assign(static_cast<std::size_t>(threads), 0.0);
  }
  // After the run: the next split gives each thread blocks in proportion to
  // its speed, blended with the last split so that one slow step does not
  // throw the split about.
  void rebalance(int threads, std::size_t blocks) {
    std::vector<std::size_t>& had = had_;  // a member: no allocation in the step
    had.resize(static_cast<std::size_t>(threads) + 1);
    for (int t = 0; t < threads; ++t) range(t, threads, blocks, had[static_cast<std::size_t>(t)], had[t + 1u]);
    if (blocks == 0) return;
    double total_rate = 0.0;
    int timed = 0;
    rate_.resize(static_cast<std::size_t>(threads));
    for (std::size_t t = 0; t < rate_.size(); ++t) {
      const double count = static_cast<double>(had[t + 1] - had[t]);
      rate_[t] = seconds_[t] > 0.0 && count > 0.0 ? count / seconds_[t] : 0.0;
      total_rate += rate_[t];
      timed += rate_[t] > 0.0;
    }
    // A thread with no blocks, or too fast to time, counts as the mean of the others.
    if (timed == 0 || !std::isfinite(total_rate)) return;
    const double mean_rate = total_rate / timed;
    total_rate = 0.0;
    for (double& r : rate_) total_rate += (r = r > 0.0 ? r : mean_rate);
    cut_.resize(static_cast<std::size_t>(threads) + 1);
    double share_sum = 0.0;
    cut_[0] = 0;
    for (std::size_t t = 0; t < rate_.size(); ++t) {
      const double was = static_cast<double>(had[t + 1] - had[t]) / static_cast<double>(blocks);
      share_sum += 0.5 * was + 0.5 * rate_[t] / total_rate;
      cut_[t + 1] = std::min(blocks, static_cast<std::size_t>(share_sum * static_cast<double>(blocks) + 0.5));
    }
    cut_.back() = blocks;
    blocks_ = blocks;
  }

 private:
  std::vector<std::size_t> cut_;  // threads + 1 block boundaries, or empty: an even split
  std::size_t blocks_ = 0;        // the block count cut_ was made for
  std::vector<double> seconds_, rate_;
  std::vector<std::size_t> had_;  // the split of the last run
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
