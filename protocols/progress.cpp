#include "progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace dem {

bool isTerminal(const std::ostream& out) {
  if (&out == &std::cerr) return isatty(STDERR_FILENO) != 0;
  if (&out == &std::cout) return isatty(STDOUT_FILENO) != 0;
  return false;
}

ProgressReporter::ProgressReporter(std::ostream& out, bool interactive, double log_interval_s)
    : out_(out), interactive_(interactive), log_interval_s_(log_interval_s) {}

void ProgressReporter::beginPhase(const std::string& phase, std::uint64_t particles, std::uint64_t steps_done,
                                  double fraction_done) {
  endPhase();
  phase_ = phase;
  particles_ = particles;
  steps_at_start_ = steps_done;
  fraction_at_start_ = std::max(0.0, fraction_done);
  phase_start_ = last_print_ = Clock::now();
  first_update_ = true;
}

void ProgressReporter::note(const std::string& message) {
  if (line_open_) out_ << '\n';
  line_open_ = false;
  out_ << message << '\n' << std::flush;
}

void ProgressReporter::endPhase() {
  if (line_open_) out_ << '\n' << std::flush;
  line_open_ = false;
}

std::string ProgressReporter::line(std::uint64_t phase_steps, double fraction, const KeyQuantity& key) const {
  const double elapsed = std::chrono::duration<double>(Clock::now() - phase_start_).count();
  const double run_here = phase_steps > steps_at_start_ ? static_cast<double>(phase_steps - steps_at_start_) : 0.0;
  const double steps_per_s = elapsed > 0.0 ? run_here / elapsed : 0.0;
  std::ostringstream s;
  s << phase_ << ":";
  if (fraction >= 0.0) s << ' ' << std::fixed << std::setprecision(1) << 100.0 * fraction << " %";
  s << " | step " << phase_steps << " | " << std::fixed << std::setprecision(0) << steps_per_s << " steps/s | "
    << std::scientific << std::setprecision(2) << steps_per_s * static_cast<double>(particles_) << " particle-steps/s";
  if (fraction > fraction_at_start_ && fraction < 1.0) {
    const double eta = elapsed * (1.0 - fraction) / (fraction - fraction_at_start_);
    s << " | ETA " << std::fixed << std::setprecision(0);
    if (eta >= 3600.0)
      s << eta / 3600.0 << " h " << std::fmod(eta, 3600.0) / 60.0 << " min";
    else if (eta >= 60.0)
      s << eta / 60.0 << " min";
    else
      s << eta << " s";
  }
  if (!key.name.empty())
    s << " | " << key.name << ' ' << std::defaultfloat << std::setprecision(4) << key.value << ' ' << key.unit;
  return s.str();
}

void ProgressReporter::update(std::uint64_t phase_steps, double fraction, const KeyQuantity& key, bool force) {
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  const double interval = interactive_ ? 0.25 : log_interval_s_;
  if (!force && !first_update_ && since < interval) return;
  if (!force && first_update_ && since < std::min(interval, 1.0)) return;
  first_update_ = false;
  last_print_ = now;
  if (interactive_) {
    out_ << "\r\033[2K" << line(phase_steps, fraction, key) << std::flush;
    line_open_ = true;
  } else {
    out_ << line(phase_steps, fraction, key) << '\n' << std::flush;
  }
}

}  // namespace dem
