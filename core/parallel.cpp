// BlockSplit's learning step (parallel.h).
#include "parallel.h"

namespace dem {

void BlockSplit::rebalance(int threads, std::size_t blocks) {
  if (period_ > 1) {
    if (summed_blocks_ != blocks) std::fill(summed_.begin(), summed_.end(), 0.0), summed_runs_ = 0, this_period_ = 1;
    summed_blocks_ = blocks;
    for (std::size_t t = 0; t < seconds_.size(); ++t) summed_[t] += seconds_[t];
    if (++summed_runs_ < this_period_) return;
    for (std::size_t t = 0; t < seconds_.size(); ++t) seconds_[t] = summed_[t], summed_[t] = 0.0;
    summed_runs_ = 0, this_period_ = std::min(period_, 2 * this_period_);
  }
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

}  // namespace dem
