// The cache lines a thread of the fused step takes over from the earlier
// threads at every step, and a way to ask for them ahead of their use.
//
// Why: an earlier thread reads the records of this thread's particles next to
// their cut (its rows reaching past its range, fused_step.h) and hands over
// the results of those pairs (handed_results.h). When this thread then moves
// those particles, each store waits for its record's line to come back from
// the other core, and each handed copy is fetched from there. On a Zen 5
// whose cores were 300-400 ns apart a round trip, the first blocks of the
// second thread's range at 30k spheres took about 60 TSC counts a particle to
// gather and move against 33 for its others (docs/performance.md, "Lines
// across the cut asked for ahead"). Asked for a few at a time while the thread
// computes the pairs of its next blocks, the lines are there when the moves
// need them. Prefetches only: nothing a step computes depends on them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "aligned_vector.h"
#include "lane.h"
#include "pair_list.h"
#include "parallel.h"

namespace dem {

// Records a cache line holds (the record arrays start on a line, aligned_vector.h).
inline constexpr std::size_t kRecordsPerLine = 64 / (kRecordWidth * sizeof(double));

// Which of a thread's particles an earlier thread reads: those with a
// partner slot in an earlier thread's rows, found for one force list and
// one range of the thread's, as the handed slots are.
struct CutLines {
  std::uint64_t list_serial = 0;            // PairList::serial they were found in (0: none)
  std::size_t begin = 0, end = 0;           // the thread's particles they were found for
  AlignedVector<std::int32_t> record_line;  // ascending: the record lines (kRecordsPerLine particles) holding them
  std::size_t blocks = 0;                   // how many blocks from `begin` hold them (0: none)
  std::size_t block_size = 0;               // of the blocks counted

  bool foundFor(std::uint64_t serial, std::size_t b, std::size_t e, std::size_t block) const {
    return list_serial == serial && begin == b && end == e && block_size == block;
  }

  // Finds them among particles [b, e) of list `v` (a list whose serial is
  // `serial`), counting blocks of `block` particles. A particle's partner
  // slots ascend, the earlier threads' rows first, so its first one tells.
  void find(const SlotView& v, std::uint64_t serial, std::size_t b, std::size_t e, std::size_t block) {
    list_serial = serial, begin = b, end = e, block_size = block;
    record_line.clear(), blocks = 0;
    const std::int32_t below = v.row[b];
    for (std::size_t i = b; i < e; ++i) {
      const std::int32_t q = v.partner_start[i];
      if (q == v.partner_start[i + 1] || v.partner_slot[q] >= below) continue;
      const auto line = static_cast<std::int32_t>(i / kRecordsPerLine);
      if (record_line.empty() || record_line.back() != line) record_line.push_back(line);
      blocks = (i - b) / block + 1;
    }
  }
};

// Asks for the lines a few at a time: each call of next() asks for its share
// of the records, for writing (`prefetchw` where the target has it, as the
// native builds on these CPUs do; a read prefetch in the portable build), so
// that the stores find their lines owned, and of the handed copies, for reading.
struct LinesAhead {
  const std::int32_t *record_line = nullptr, *record_line_end = nullptr;
  double *pos = nullptr, *vel = nullptr, *spin = nullptr;  // the record arrays (lane.h)
  std::size_t record_lines_per_call = 0;
  const char* copies = nullptr;  // the handed copies' bytes
  std::size_t copy_bytes = 0, copy_offset = 0;
  std::size_t copy_lines_per_call = 0;

  // Shares that ask for every line in `calls` calls.
  void spread(std::size_t calls) {
    calls = calls > 0 ? calls : 1;
    const auto lines = static_cast<std::size_t>(record_line_end - record_line);
    record_lines_per_call = (lines + calls - 1) / calls;
    copy_lines_per_call = ((copy_bytes + 63) / 64 + calls - 1) / calls;
  }
  bool done() const { return record_line == record_line_end && copy_offset >= copy_bytes; }
  void next() {
    for (std::size_t k = 0; k < record_lines_per_call && record_line < record_line_end; ++k, ++record_line) {
      const std::size_t at = static_cast<std::size_t>(*record_line) * kRecordsPerLine * kRecordWidth;
      __builtin_prefetch(pos + at, 1), __builtin_prefetch(vel + at, 1), __builtin_prefetch(spin + at, 1);
    }
    for (std::size_t k = 0; k < copy_lines_per_call && copy_offset < copy_bytes; ++k, copy_offset += 64)
      __builtin_prefetch(copies + copy_offset, 0, 2);
  }
};

}  // namespace dem
