#include "interrupt.h"

#include <signal.h>

#include <atomic>

namespace swarmpc::cli {
namespace {

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

void OnInterrupt(int sig) {
  if (g_interrupted.exchange(true)) {  // the second one: the default action, at once
    signal(sig, SIG_DFL);
    raise(sig);
  }
}

}  // namespace

void CatchInterrupts() {
  struct sigaction action = {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool Interrupted() { return g_interrupted.load(); }

}  // namespace swarmpc::cli
