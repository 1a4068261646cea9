// A force-list refresh in the list's own arrays. Between two cell searches
// the candidates stay, so the old and the new list are two subsets of one
// candidate list, each in candidate order: a contact kept moves, with its
// history and last force, to its new slot, and a new one starts from zero.
// A fresh list instead first touches some six megabytes of new pages at 30k
// spheres, which on these VMs costs about 8 us a 4 KiB page, and holds two
// lists at once while it is built (docs/performance.md, "Force-list refreshes
// in the list's own arrays").
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "pair_list.h"

namespace dem {

namespace {

// What a candidate is: close now, and in the old list.
constexpr std::uint8_t kClose = 1, kInOld = 2;

// One thread's stretch of rows and where its slots lie; a cache line each,
// so that the threads' blocks do not share one.
struct alignas(64) RowBlock {
  std::size_t row_begin = 0, row_end = 0;
  std::size_t old_begin = 0;  // its first slot in the old list
  std::size_t kept = 0;       // its slots in both lists
  std::size_t fresh = 0;      // its slots in the new list
  std::size_t new_begin = 0;  // its first slot in the new list
  bool matched = true;        // every old slot of its rows is one of its candidates
};

// What a slot carries besides its pair: the history and the last result.
class Payload {
 public:
  explicit Payload(PairList& list) : result_(list.result.data()) {
    for (auto& column : list.history) history_.push_back(column.data());
  }
  void move(std::size_t to, std::size_t from) const {
    for (double* h : history_) h[to] = h[from];
    result_[to] = result_[from];
  }
  void clear(std::size_t at) const {
    for (double* h : history_) h[at] = 0.0;
    result_[at] = PairResult{};
  }
  void moveRange(std::size_t to, std::size_t from, std::size_t count) const {
    for (double* h : history_) std::memmove(h + to, h + from, count * sizeof(double));
    std::memmove(result_ + to, result_ + from, count * sizeof(PairResult));
  }

 private:
  std::vector<double*> history_;
  PairResult* result_;
};

// Marks the block's candidates and counts its slots; the old list's rows are
// merged with the candidate rows, both ascending in the second member.
void markCandidates(const ParticleStore& particles, const CandidateList& candidates, double gap, const PairList& list,
                    bool results_current, std::uint8_t* state, RowBlock& b) {
  const auto x = particles.pos(0), y = particles.pos(1), z = particles.pos(2), r = particles.radius();
  b.old_begin = static_cast<std::size_t>(list.row_start[b.row_begin]);
  std::size_t fresh = 0, kept = 0;  // counted here, not in b: the stores to state may alias it
  bool matched = true;
  for (std::size_t i = b.row_begin; i < b.row_end; ++i) {
    std::size_t old = static_cast<std::size_t>(list.row_start[i]);
    const std::size_t old_end = static_cast<std::size_t>(list.row_start[i + 1]);
    for (std::size_t k = static_cast<std::size_t>(candidates.row_start[i]);
         k < static_cast<std::size_t>(candidates.row_start[i + 1]); ++k) {
      const std::int32_t j = candidates.second[k];
      const std::size_t p = static_cast<std::size_t>(j);
      const bool in_old = old < old_end && list.second[old] == j;
      // A pair that carries a force stays, however far apart its members are
      // now: in a wave of steps (step_wave.h) a particle may yet gather it.
      const bool carries = in_old && results_current && list.carriesForce(old);
      old += in_old ? 1 : 0;
      const double dx = x[p] - x[i], dy = y[p] - y[i], dz = z[p] - z[i];
      const double reach = r[i] + r[p] + gap;
      const bool close = carries || dx * dx + dy * dy + dz * dz < reach * reach;
      state[k] = static_cast<std::uint8_t>((close ? kClose : 0) | (in_old ? kInOld : 0));
      fresh += close ? 1 : 0;
      kept += close && in_old ? 1 : 0;
    }
    matched = matched && old == old_end;
  }
  b.fresh = fresh, b.kept = kept, b.matched = matched;
}

template <class Visit>
void forEachCandidate(const CandidateList& candidates, const RowBlock& b, Visit&& visit) {
  for (std::size_t i = b.row_begin; i < b.row_end; ++i)
    for (std::size_t k = static_cast<std::size_t>(candidates.row_start[i]);
         k < static_cast<std::size_t>(candidates.row_start[i + 1]); ++k)
      visit(i, k);
}

// The block's kept slots, in order, to the head of its old slots (each moves
// down or stays, so ascending order reads every slot before it is written).
void compactBlock(const CandidateList& candidates, const std::uint8_t* state, const Payload& payload,
                  const RowBlock& b) {
  std::size_t from = b.old_begin, to = b.old_begin;
  forEachCandidate(candidates, b, [&](std::size_t, std::size_t k) {
    if (!(state[k] & kInOld)) return;
    if (state[k] & kClose) {
      if (to != from) payload.move(to, from);
      ++to;
    }
    ++from;
  });
}

// Each block's kept slots from the head of its old slots to the head of its
// new ones. No block lands on one not yet moved: those moving down go in
// ascending order, then those moving up in descending order.
void placeBlocks(const std::vector<RowBlock>& blocks, std::size_t count, const Payload& payload) {
  for (std::size_t t = 0; t < count; ++t)
    if (blocks[t].new_begin < blocks[t].old_begin)
      payload.moveRange(blocks[t].new_begin, blocks[t].old_begin, blocks[t].kept);
  for (std::size_t t = count; t-- > 0;)
    if (blocks[t].new_begin > blocks[t].old_begin)
      payload.moveRange(blocks[t].new_begin, blocks[t].old_begin, blocks[t].kept);
}

// The block's kept slots spread out to their new slots, and its new contacts
// cleared, from the end (each moves up or stays, so descending order reads
// every slot before it is written).
void expandBlock(const CandidateList& candidates, const std::uint8_t* state, const Payload& payload,
                 const RowBlock& b) {
  std::size_t to = b.new_begin + b.fresh, from = b.new_begin + b.kept;
  for (std::size_t i = b.row_end; i-- > b.row_begin;)
    for (std::size_t k = static_cast<std::size_t>(candidates.row_start[i + 1]);
         k-- > static_cast<std::size_t>(candidates.row_start[i]);) {
      if (!(state[k] & kClose)) continue;
      --to;
      if (state[k] & kInOld) {
        --from;
        if (to != from) payload.move(to, from);
      } else {
        payload.clear(to);
      }
    }
}

// The block's rows and members in the new list.
void writeBlockIndex(const CandidateList& candidates, const std::uint8_t* state, const RowBlock& b, PairList& list) {
  std::size_t slot = b.new_begin;
  for (std::size_t i = b.row_begin; i < b.row_end; ++i) {
    list.row_start[i] = static_cast<std::int32_t>(slot);
    for (std::size_t k = static_cast<std::size_t>(candidates.row_start[i]);
         k < static_cast<std::size_t>(candidates.row_start[i + 1]); ++k) {
      if (!(state[k] & kClose)) continue;
      list.first[slot] = static_cast<std::int32_t>(i);
      list.second[slot++] = candidates.second[k];
    }
  }
}

// Slots the list's arrays hold without growing.
std::size_t room(const PairList& list) {
  std::size_t slots =
      std::min({list.first.capacity(), list.second.capacity(), list.partner_slot.capacity(), list.result.capacity()});
  for (const auto& column : list.history) slots = std::min(slots, column.capacity());
  return slots;
}

void resizeSlots(PairList& list, std::size_t slots) {
  list.first.resize(slots);
  list.second.resize(slots);
  list.result.resize(slots);
  for (auto& column : list.history) column.resize(slots);
}

}  // namespace

bool refreshPairList(const ParticleStore& particles, const CandidateList& candidates, double gap, int history_size,
                     PairList& list, PastResults past_results) {
  const std::size_t n = particles.size();
  const std::size_t old_size = list.size();
  if (list.row_start.size() != n + 1 || candidates.row_start.size() != n + 1 || list.result.size() != old_size ||
      list.history.size() != static_cast<std::size_t>(history_size))
    return false;
  for (const auto& column : list.history)
    if (column.size() != old_size) return false;

  FillLaterVector<std::uint8_t> state(candidates.size());
  std::vector<RowBlock> blocks(static_cast<std::size_t>(std::max(omp_get_max_threads(), 1)));
  const std::size_t slot_room = room(list);
  bool fits = true;
  std::size_t slots = 0, team_size = 0;
#pragma omp parallel
  {
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t team = static_cast<std::size_t>(omp_get_num_threads());
    if (team <= blocks.size()) {
      RowBlock& b = blocks[t];
      b.row_begin = n * t / team, b.row_end = n * (t + 1) / team;
      markCandidates(particles, candidates, gap, list, past_results == PastResults::Current, state.data(), b);
    }
#pragma omp barrier
#pragma omp single
    {
      team_size = team;
      fits = team <= blocks.size();
      for (std::size_t u = 0; fits && u < team; ++u) {
        blocks[u].new_begin = slots;
        slots += blocks[u].fresh;
        fits = blocks[u].matched;
      }
      fits = fits && slots <= slot_room;
      if (fits) resizeSlots(list, std::max(old_size, slots));
    }
    if (fits) {
      const Payload payload(list);
      const RowBlock& b = blocks[t];
      compactBlock(candidates, state.data(), payload, b);
#pragma omp barrier
#pragma omp single
      placeBlocks(blocks, team_size, payload);
      expandBlock(candidates, state.data(), payload, b);
      writeBlockIndex(candidates, state.data(), b, list);
    }
  }
  if (!fits) return false;
  resizeSlots(list, slots);
  list.row_start[n] = static_cast<std::int32_t>(slots);
  transposePairList(list);
  list.serial = PairList::nextSerial();  // new pairs: caches of the old list's structure are void
  return true;
}

}  // namespace dem
