#pragma once

#include <string>

// `evowalk info`: the summary of a run log or of a sweep directory.
namespace evowalk {

// The options of `evowalk info`.
struct InfoArgs {
  std::string path;
  bool json = false;
};

// Prints the summary of a run (RUN.h5) or a sweep (its directory); returns the exit code.
int run_info(const InfoArgs& args);

}  // namespace evowalk
