#include "stop_request.h"

#include <pthread.h>
#include <signal.h>

#include <csignal>

namespace dem {
namespace {

// sig_atomic_t: the one type a signal handler may write portably.
volatile std::sig_atomic_t g_stop_requested = 0;
// A SIGINT or SIGTERM came: the next one ends the process.
volatile std::sig_atomic_t g_signalled = 0;

extern "C" void onStopSignal(int signal) {
  if (g_signalled) {
    // Asked twice: give up on the checkpoint and end now, as without a handler.
    std::signal(signal, SIG_DFL);
    std::raise(signal);
    return;
  }
  g_signalled = 1;
  g_stop_requested = 1;
}

extern "C" void onForwardedStop(int) { g_stop_requested = 1; }

}  // namespace

void installStopHandlers() {
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  std::signal(kForwardedStopSignal, onForwardedStop);
  sigset_t forwarded;
  sigemptyset(&forwarded);
  sigaddset(&forwarded, kForwardedStopSignal);
  pthread_sigmask(SIG_UNBLOCK, &forwarded, nullptr);
}

bool stopRequested() { return g_stop_requested != 0; }
void requestStop() { g_stop_requested = 1; }
void clearStopRequest() {
  g_stop_requested = 0;
  g_signalled = 0;
}

}  // namespace dem
