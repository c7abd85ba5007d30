#pragma once

#include <cstdint>
#include <string>

#include "job.hpp"
#include "runlog.hpp"
#include "transport.hpp"

namespace evowalk {

struct RunOptions {
  std::string out;           // output directory; empty: the job's run.output
  bool restart = false;      // start over even if the output holds a run of this job
  bool quiet = false;        // no progress lines
  std::string command_line;  // for the provenance record
};

struct RunSummary {
  std::string path;  // the run.h5
  RunStatus status = RunStatus::kRunning;
  bool already_complete = false;  // nothing ran: the output held this job, complete
  std::int64_t generations = 0;
  double best_fitness = 0;
  std::int64_t evaluations = 0;
  double wall_seconds = 0;
  double evaluation_seconds = 0;  // of wall_seconds; the rest is GA, logging and bookkeeping
  long peak_rss_kb = 0;
};

// Makes SIGTERM and SIGUSR1 request a stop: run_job finishes and logs the current generation,
// marks the run stopped and returns, so the run can be resumed by running it again.
void install_stop_handlers();

// Runs the job's genetic algorithm on one island, logging every generation to
// OUT/<run name>/run.h5, and returns what happened. An incomplete log of the same job (stopped,
// or killed at any moment) is resumed from its last complete generation, giving the same bits as
// an uninterrupted run; a complete one is left as it is. A log of a different job in that place
// is refused (InputError naming the keys that differ).
// Under MPI the islands are spread over the ranks (at most one rank per island); rank 0 writes
// the log. The log's contents do not depend on the number of ranks.
RunSummary run_job(const Job& job, const RunOptions& options, Transport& transport);

}  // namespace evowalk
