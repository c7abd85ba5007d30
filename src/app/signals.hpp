#pragma once

// The stop signals: SIGTERM, SIGUSR1, SIGHUP and Ctrl-C stop a run resumably; a second Ctrl-C
// aborts it.
namespace evowalk {

// Makes SIGTERM, SIGUSR1, SIGHUP and a first SIGINT (Ctrl-C) request a stop: run_job gives up
// the generation it is evaluating (or, if its evaluation is over, logs it), marks the run stopped
// and returns within seconds, however long a generation is, so the run can be resumed by running
// it again; a second SIGINT aborts. Also unblocks them: the `evowalk` launcher starts the
// program with them blocked, so that a signal during start-up waits for these handlers instead
// of killing it. Called before main (see main.cpp).
void install_stop_handlers();

// Gives the stop signals back the action they had when the process started, for the commands
// that do not run a job; one that arrived meanwhile takes effect now. (A signal the process was
// started with ignored is never taken over.)
void release_stop_handlers();

// True once a stop was requested (on this process).
bool stop_requested();

// Blocks the stop signals on the calling thread, so that they interrupt the run loop's thread
// alone: for the threads a run starts.
void block_stop_signals();

}  // namespace evowalk
