// Progress of a run: on a terminal, one line per phase rewritten in place;
// otherwise (a log file, a batch job) a plain line every few seconds.
#pragma once

#include <chrono>
#include <cstdint>
#include <ostream>
#include <string>

#include "lab_test.h"

namespace dem {

class ProgressReporter {
 public:
  // interactive: rewrite one line (a terminal); else log lines every log_interval_s.
  ProgressReporter(std::ostream& out, bool interactive, double log_interval_s);

  // A phase starts: the line for the previous one is closed.
  // A phase resumed from a checkpoint starts with steps and a fraction already
  // done; rates and the ETA count only what this process runs.
  void beginPhase(const std::string& phase, std::uint64_t particles, std::uint64_t steps_done = 0,
                  double fraction_done = 0.0);
  // fraction < 0: unknown (a consolidation runs until equilibrium).
  void update(std::uint64_t phase_steps, double fraction, const KeyQuantity& key, bool force = false);
  // A plain message between progress lines.
  void note(const std::string& message);
  void endPhase();

 private:
  using Clock = std::chrono::steady_clock;
  std::string line(std::uint64_t phase_steps, double fraction, const KeyQuantity& key) const;

  std::ostream& out_;
  bool interactive_;
  double log_interval_s_;
  std::string phase_;
  std::uint64_t particles_ = 0;
  Clock::time_point phase_start_, last_print_;
  std::uint64_t steps_at_start_ = 0;
  double fraction_at_start_ = 0.0;
  bool line_open_ = false;
  bool first_update_ = true;
};

// True when the stream is standard error or output on a terminal.
bool isTerminal(const std::ostream& out);

}  // namespace dem
