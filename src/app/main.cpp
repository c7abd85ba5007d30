#include "cli.hpp"
#include "run.hpp"

namespace {

// evowalk-main, the program the `evowalk` launcher (launcher.cpp) runs. The stop handlers are
// installed as early as a program can act, before the shared libraries initialise; until then
// the launcher has the stop signals blocked, so one sent right after launch (a batch system's, a
// test's) waits and asks for a stop instead of killing the process.
void install_early(int, char**, char**) { evowalk::install_stop_handlers(); }

}  // namespace

__attribute__((section(".preinit_array"),
               used)) void (*const evowalk_preinit)(int, char**, char**) = install_early;

int main(int argc, char** argv) { return evowalk::run_cli(argc, argv); }
