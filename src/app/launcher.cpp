// The `evowalk` command: blocks the stop signals (SIGTERM, SIGUSR1, SIGINT, SIGHUP), then becomes
// the program itself, evowalk-main, which unblocks them once its handlers are installed.
//
// evowalk-main loads some fifty shared libraries (Bullet, Open MPI, HDF5 and theirs); on a busy
// node that takes tens of milliseconds, during which a stop signal (a batch system's, a script's)
// would kill it. Blocked, the signal waits, and becomes a graceful stop. This launcher is linked
// statically and uses nothing but a few system calls, so it blocks them at its first line.
#include <limits.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

int main(int argc, char** argv) {
  (void)argc;
  sigset_t stops;
  sigemptyset(&stops);
  sigaddset(&stops, SIGTERM);
  sigaddset(&stops, SIGUSR1);
  sigaddset(&stops, SIGINT);
  sigaddset(&stops, SIGHUP);
  sigprocmask(SIG_BLOCK, &stops, nullptr);

  // evowalk-main lives beside this file (a build tree) or in EVOWALK_PROGRAM_DIR relative to it
  // (an install: ../libexec/evowalk).
  char self[PATH_MAX];
  const ssize_t length = readlink("/proc/self/exe", self, sizeof self - 1);
  if (length <= 0) {
    std::fprintf(stderr, "evowalk: cannot find itself (/proc/self/exe: %s)\n",
                 std::strerror(errno));
    return 1;
  }
  self[length] = '\0';
  char* slash = std::strrchr(self, '/');
  if (slash != nullptr) *slash = '\0';
  const char* const places[] = {"%s/evowalk-main", "%s/" EVOWALK_PROGRAM_DIR "/evowalk-main"};
  char program[PATH_MAX + 64];
  int error = 0;
  for (const char* place : places) {
    std::snprintf(program, sizeof program, place, self);
    execv(program, argv);  // argv as given: messages name the command as the user typed it
    if (error == 0 || errno != ENOENT) error = errno;
  }
  std::fprintf(stderr, "evowalk: cannot run %s/evowalk-main: %s\n", self, std::strerror(error));
  return 1;
}
