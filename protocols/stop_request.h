// A polite stop for long runs: SIGINT or SIGTERM (Ctrl-C, `kill`, a batch
// system's time limit) asks the run to write a checkpoint at the end of its
// present chunk of steps and exit, so nothing since the last checkpoint is lost.
#pragma once

#include <csignal>
#include <stdexcept>

namespace dem {

// The signal `dem sweep --jobs` passes its stop request on with to the point
// runs it started. Unlike SIGINT and SIGTERM it never ends a run at once: the
// runs may have had the user's own Ctrl-C, or the batch system's SIGTERM,
// already, and a second of those would.
constexpr int kForwardedStopSignal = SIGUSR1;

// Route SIGINT and SIGTERM to the request flag (dem run, dem sweep). A second
// of them while the first is pending ends the process at once. Also routes
// kForwardedStopSignal to the flag, and unblocks it: a sweep's job blocks it
// until its run is ready for it (its default action would end the process).
void installStopHandlers();

bool stopRequested();
void requestStop();  // what the handlers do; also for tests
void clearStopRequest();

// Thrown by a run that stopped on request after writing its checkpoint.
class RunStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dem
