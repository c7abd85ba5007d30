#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "trial_and_error.hpp"

// `evowalk adapt`: a damaged walker recovers with a behaviour-performance map (Intelligent Trial
// and Error), or with one of its baselines, a trial being one evaluation of the damaged walker.
namespace evowalk {

struct AdaptArgs {
  std::string map;               // the map's run.h5
  std::string damage;            // KIND[,key=value...]: the [damage] table's keys
  std::vector<std::string> set;  // more overrides of the map's job for the damaged world
  std::string method = "ite";
  int trials = 20;
  std::string out;  // the adaptation's log, if given
  int island = 0;
  std::int64_t generation = -1;  // the archive after this generation; -1: the last
  std::uint64_t seed = 1;
  int ga_population = 5;
  TrialAndErrorSettings settings;
  std::string replay;  // an adaptation's log to run again and compare
  bool json = false;
  std::string trajectory;             // records one trial's episode (scenario 0) to this file
  int trajectory_trial = -1;          // that trial, from 0; -1: the best
  std::int64_t trajectory_every = 1;  // record every n-th step
  std::string command_line;           // for the log
  // The options given that make a fresh adaptation (--damage, --method, ...), which a replay
  // refuses: it takes them from its log.
  std::vector<std::string> fresh_options;
};

// `evowalk info ADAPT.h5`: prints the summary of an adaptation's log (one JSON object with
// `json`); returns the exit code.
int print_adapt_info(const std::string& path, bool json);

// Runs the adaptation (or replays one) and prints it; returns the exit code (1 where a replay
// does not reproduce its log bit for bit).
int run_adapt(const AdaptArgs& args);

}  // namespace evowalk
