// A choice between two ways of running a step that give the same bits, made
// by timing both now and then and keeping the faster: which one wins depends
// on the machine and on how far apart its cores are at the time, and both
// change under a long run. Used for handing the fused step's results across
// the threads' cut over (fused_loop.h) and for running a small system's step
// on one thread (System::step).
#pragma once

#include <algorithm>
#include <cstdint>

namespace dem {

class TimedChoice {
 public:
  static constexpr std::uint64_t kPeriod = 1024;  // calls from one trial to the next, unless given
  static constexpr std::uint64_t kTrial = 32;     // calls each way in a trial
  static constexpr std::uint64_t kSettle = 8;     // of which the first are not timed: the caches settle

  struct Settings {
    std::uint64_t period = kPeriod;
    std::uint64_t first_trial = 0;   // the call of the first trial (the first way until then)
    double second_way_margin = 0.0;  // the second way is chosen when the first takes more than (1 + this) times as long
  };
  TimedChoice() = default;
  explicit TimedChoice(const Settings& settings) : settings_(settings) {
    settings_.period = std::max(settings_.period, 2 * kTrial);
  }

  // Whether call number `call` goes the first way: the first kTrial calls of
  // each period do, the next kTrial do not, the rest as the last trial chose.
  bool firstWay(std::uint64_t call) const {
    if (call < settings_.first_trial) return first_;
    const std::uint64_t phase = (call - settings_.first_trial) % settings_.period;
    return phase < kTrial ? true : phase < 2 * kTrial ? false : first_;
  }
  std::uint64_t period() const { return settings_.period; }
  // Call `call` took `seconds`; the last call of a trial makes the choice.
  // Calls that could not be timed are not recorded (a smaller team, say):
  // a trial then compares the means of the calls it has, and one whose last
  // call went unrecorded keeps the last choice, its times not carried on.
  void record(std::uint64_t call, double seconds) {
    if (call < settings_.first_trial) return;
    const std::uint64_t phase = (call - settings_.first_trial) % settings_.period;
    const std::uint64_t trial = (call - settings_.first_trial) / settings_.period;
    if (phase >= 2 * kTrial || phase % kTrial < kSettle) return;
    if (trial != trial_) trial_ = trial, first_way_ = second_way_ = {};
    Times& side = phase < kTrial ? first_way_ : second_way_;
    side.seconds += seconds, ++side.calls;
    if (phase == 2 * kTrial - 1 && first_way_.calls > 0)  // the means, without a division
      first_ = first_way_.seconds * static_cast<double>(second_way_.calls) <=
               (1.0 + settings_.second_way_margin) * second_way_.seconds * static_cast<double>(first_way_.calls);
  }
  // The way the last trial chose (the first before any trial).
  bool chosen() const { return first_; }

 private:
  struct Times {
    double seconds = 0.0;  // of the trial's timed calls one way
    std::uint64_t calls = 0;
  };
  Settings settings_;
  bool first_ = true;
  std::uint64_t trial_ = 0;  // the trial whose calls first_way_ and second_way_ hold
  Times first_way_, second_way_;
};

}  // namespace dem
