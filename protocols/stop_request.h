// A polite stop for long runs: SIGINT or SIGTERM (Ctrl-C, `kill`, a batch
// system's time limit) asks the run to write a checkpoint at the end of its
// present chunk of steps and exit, so nothing since the last checkpoint is lost.
#pragma once

#include <stdexcept>

namespace dem {

// Route SIGINT and SIGTERM to the request flag (dem run, dem sweep). A second
// signal while the first is pending ends the process at once.
void installStopHandlers();

bool stopRequested();
void requestStop();     // what the handlers do; also for tests
void clearStopRequest();

// Thrown by a run that stopped on request after writing its checkpoint.
class RunStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dem
