// What the fused step (fused_step.h) keeps between its calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "handed_results.h"
#include "parallel.h"

namespace dem {

// The fused step's loop (fused_step.h): its split of the particle blocks;
// each thread's runs of rows that reach a later thread's particles, and its
// handed results (handed_results.h), both kept while the force list and the
// thread's range stay; each thread's signs that it has found its handed slots
// and handed over its results this call; each thread's largest displacement.
struct FusedLoop {
  struct Reaching {
    std::uint64_t list_serial = 0;                          // PairList::serial the runs were found in (0: none)
    std::size_t begin = 0, end = 0;                         // the thread's range searched; a row reaches past `end`
    std::vector<std::pair<std::size_t, std::size_t>> runs;  // [begin, end) rows
  };
  struct alignas(64) Done {  // a cache line each: threads poll the others'
    std::uint64_t call = 0;
  };
  BlockSplit split;
  std::vector<Reaching> reaching;     // [thread]
  std::vector<HandedResults> handed;  // [thread]: the copies of earlier threads' slots it gathers
  std::vector<Done> found;            // [thread]: the call for which its handed slots are found
  std::vector<Done> done;             // [thread]: the call whose reaching rows it has computed and handed over
  std::vector<double> max_d2;         // [thread], m^2
  std::uint64_t calls = 0;

  void prepare(int threads) {
    const auto count = static_cast<std::size_t>(threads);
    split.prepare(threads);
    if (reaching.size() < count) reaching.resize(count);
    if (handed.size() < count) handed.resize(count);
    if (found.size() < count) found.resize(count);
    if (done.size() < count) done.resize(count);
    max_d2.assign(count, 0.0);
  }
};

}  // namespace dem
