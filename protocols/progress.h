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
  void beginPhase(const std::string& phase, std::uint64_t particles);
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
  bool line_open_ = false;
  bool first_update_ = true;
};

// True when the stream is standard error or output on a terminal.
bool isTerminal(const std::ostream& out);

}  // namespace dem
