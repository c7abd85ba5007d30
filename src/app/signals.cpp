#include "signals.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <iterator>

namespace evowalk {
namespace {

// Set by a signal handler and read by every thread of the run: a lock-free atomic, which a
// handler may store to.
std::atomic<int> stop_signal = 0;
static_assert(std::atomic<int>::is_always_lock_free);

// SIGHUP too: a closed terminal or ssh session stops the run as SIGTERM does, resumable, where it
// used to kill it (nohup, which starts the program with SIGHUP ignored, still keeps it running).
constexpr int kStopSignals[] = {SIGTERM, SIGUSR1, SIGINT, SIGHUP};

void set_handler(int signal, void (*handler)(int)) {
  struct sigaction action {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  sigaction(signal, &action, nullptr);
}

// Only async-signal-safe calls: sigaction, raise, write.
// The signal is recorded before anything else, in one exchange: the process has several threads,
// and a second Ctrl-C may run this handler on another thread while the first is still writing
// its note; it must see the first and abort, not take itself for the first.
extern "C" void request_stop(int signal) {
  const int previous = stop_signal.exchange(signal);
  if (signal == SIGINT && previous == SIGINT) {
    // A second Ctrl-C aborts at once; the log resumes from its last complete generation.
    set_handler(SIGINT, SIG_DFL);
    raise(SIGINT);
    return;
  }
  if (signal == SIGINT) {
    constexpr char kNote[] =
        "\nevowalk: Ctrl-C: stopping; a generation still being evaluated is given up and runs "
        "again on resume (Ctrl-C again aborts)\n";
    [[maybe_unused]] const ssize_t written = write(STDERR_FILENO, kNote, sizeof kNote - 1);
  }
}

sigset_t stop_signal_set() {
  sigset_t stops;
  sigemptyset(&stops);
  for (int signal : kStopSignals) sigaddset(&stops, signal);
  return stops;
}

// What each stop signal did before install_stop_handlers, for release_stop_handlers.
struct sigaction inherited[std::size(kStopSignals)];

}  // namespace

bool stop_requested() { return stop_signal.load(std::memory_order_relaxed) != 0; }

void install_stop_handlers() {
  for (std::size_t k = 0; k < std::size(kStopSignals); ++k) {
    sigaction(kStopSignals[k], nullptr, &inherited[k]);
    // A signal the process was started with ignored stays ignored (as a shell does for the
    // SIGINT of a background job): whoever started it meant that.
    if (inherited[k].sa_handler != SIG_IGN) set_handler(kStopSignals[k], request_stop);
  }
  // The launcher (src/app/launcher.cpp) started this program with them blocked.
  const sigset_t stops = stop_signal_set();
  sigprocmask(SIG_UNBLOCK, &stops, nullptr);
}

void block_stop_signals() {
  const sigset_t stops = stop_signal_set();
  pthread_sigmask(SIG_BLOCK, &stops, nullptr);
}

void release_stop_handlers() {
  for (std::size_t k = 0; k < std::size(kStopSignals); ++k) {
    sigaction(kStopSignals[k], &inherited[k], nullptr);
  }
  if (stop_signal != 0) raise(stop_signal);
}

}  // namespace evowalk
