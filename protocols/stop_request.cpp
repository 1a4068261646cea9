#include "stop_request.h"

#include <csignal>

namespace dem {
namespace {

// sig_atomic_t: the one type a signal handler may write portably.
volatile std::sig_atomic_t g_stop_requested = 0;

extern "C" void onStopSignal(int signal) {
  if (g_stop_requested) {
    // Asked twice: give up on the checkpoint and end now, as without a handler.
    std::signal(signal, SIG_DFL);
    std::raise(signal);
    return;
  }
  g_stop_requested = 1;
}

}  // namespace

void installStopHandlers() {
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
}

bool stopRequested() { return g_stop_requested != 0; }
void requestStop() { g_stop_requested = 1; }
void clearStopRequest() { g_stop_requested = 0; }

}  // namespace dem
