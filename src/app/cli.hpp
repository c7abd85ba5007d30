#pragma once

namespace evowalk {

// The `evowalk` command line: parses the arguments, runs the subcommand and returns the exit
// code (0 success, 1 the run failed, 2 bad input).
int run_cli(int argc, char** argv);

}  // namespace evowalk
