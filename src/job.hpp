#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "episode.hpp"
#include "ga.hpp"
#include "island.hpp"

namespace evowalk {

// The `[run]` table.
struct RunConfig {
  std::string name = "evowalk";  // the run's directory under the output directory
  std::uint64_t seed = 1;
  int generations = 300;            // generations at most, the initial population included
  double fitness_threshold = 0.95;  // the run completes once the best fitness reaches it
  std::string output = "out";       // output directory, relative to the working directory
};

// The `[parallel]` table.
struct ParallelConfig {
  int threads = 0;  // OpenMP threads per rank; 0: OMP_NUM_THREADS or all cores
};

// A job file as read: everything it resolves to, and its text.
struct Job {
  std::string path;
  std::string text;  // as given
  RunConfig run;
  GaConfig ga;
  IslandConfig islands;
  ParallelConfig parallel;
  EvalSettings eval;
};

// Reads and validates a job file, with `overrides` ("dotted.key=value", as --set gives them)
// applied first. Every key has a default; unknown keys, wrong types and out-of-range or
// inconsistent values throw InputError naming file, line, key and expectation.
Job load_job(const std::string& path, const std::vector<std::string>& overrides = {});

// Same, from TOML text; `source` names it in error messages.
Job parse_job(std::string_view text, std::string_view source,
              const std::vector<std::string>& overrides = {});

// The job with every key resolved, as TOML that parse_job reads back to the same job.
std::string resolved_toml(const Job& job);

}  // namespace evowalk
