#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "error.hpp"
#include "job.hpp"
#include "runlog.hpp"
#include "signals.hpp"
#include "transport.hpp"

namespace evowalk {

struct RunOptions {
  std::string out;           // output directory; empty: the job's run.output
  std::string run_dir;       // the run's own directory, if not OUT/<run name> (sweep points)
  bool restart = false;      // start over even if the output holds a run of this job
  bool quiet = false;        // no progress lines
  std::string command_line;  // for the provenance record
  // Called every few milliseconds while the run evaluates, on the thread that talks MPI: a
  // sweep's point lets the sweep's count on this rank answer the other groups meanwhile.
  std::function<void()> progress;
};

// Where the time of a run went, summed over the generations this process ran, and what crossed
// between ranks: the figures behind the overhead line of the summary.
struct RunTimings {
  double evaluation = 0;              // s, evaluating this rank's individuals
  double breeding = 0;                // s, telling and breeding the islands this rank owns
  double sharing = 0;                 // s, sending what the owners of islands bred to the ranks
                                      // that evaluate it, each migrant to its target's owner, and
                                      // the states and genomes rank 0 logs
  double sharing_wait = 0;            // s, of `sharing`: at barriers, waiting for the slowest rank
  double sharing_transfer = 0;        // s, of `sharing`: in its collectives
  double sharing_unpack = 0;          // s, of `sharing`: taking in what came (the rest is packing)
  double waiting = 0;                 // s, waiting for the slowest rank to finish evaluating
  double gather = 0;                  // s, sharing the evaluation results between ranks
  double migration = 0;               // s, moving migrants between islands
  double write = 0;                   // s, the loop's share of the log (rank 0): handing each
                                      // generation to the writer, waiting for it when it lags
  double write_final = 0;             // s, at the end, waiting for the writer to write what it
                                      // still held (rank 0; once per run, not in `write`)
  double writer = 0;                  // s, the writer thread's own writes, behind the loop (rank 0)
  double stop_check = 0;              // s, the collective that agrees on a stop
  std::int64_t steps = 0;             // simulated by the evaluations of every rank
  std::int64_t evaluated = 0;         // (individual, scenario) episodes this rank evaluated
  std::int64_t gathered_bytes = 0;    // received by this rank from the result gathers
  std::int64_t shared_bytes = 0;      // received by this rank in the sharing
  std::int64_t shared_bytes_out = 0;  // sent by this rank in the sharing
  std::int64_t collectives = 0;       // MPI collectives called (0 without MPI)
};

struct RunSummary {
  std::string path;  // the run.h5
  RunStatus status = RunStatus::kRunning;
  bool already_complete = false;  // nothing ran: the output held this job, complete
  std::int64_t generations = 0;
  double best_fitness = 0;
  std::int64_t generations_run = 0;     // by this call (not counting those resumed from)
  std::int64_t evaluations = 0;         // performed by this call
  std::int64_t evaluations_before = 0;  // logged before this call, by the generations resumed from
  double wall_seconds = 0;
  RunTimings timings;  // of wall_seconds
  // The first generation rank 0 left to the other ranks to evaluate (parallel.writer_rank), or -1.
  std::int64_t writer_rank_from = -1;
  // The generation a stop gave up while it was being evaluated (not logged), or -1.
  std::int64_t given_up_generation = -1;
  long peak_rss_kb = 0;
};

// The run is being written by another process (its directory's lock is held): a sweep skips
// such a point, a single run is refused with exit code 2.
class RunBusy : public InputError {
 public:
  RunBusy(const std::string& message, std::string holder)
      : InputError(message), holder_(std::move(holder)) {}
  // Who writes the run, as LockHolder::text() says (on rank 0; elsewhere "see rank 0").
  const std::string& holder() const { return holder_; }

 private:
  std::string holder_;
};

// Runs the job's genetic algorithm on its islands, logging every generation to
// OUT/<run name>/run.h5, and returns what happened. Rank 0 holds the run directory's lock
// throughout (RunBusy if another process does). An incomplete log of the same job (stopped, or
// killed at any moment) is resumed from its last complete generation, giving the same bits as an
// uninterrupted run; a complete one is left as it is; one that only asks for more generations
// or a higher threshold is extended. A log of another job, or a damaged one, is refused
// (InputError naming the keys that differ, or the damage) unless options.restart.
// Under MPI each island is told and bred by its owner rank (owners.hpp), every rank evaluates its
// share of each generation, and rank 0 writes the log. The log's contents do not depend on the
// number of ranks or threads.
RunSummary run_job(const Job& job, const RunOptions& options, Transport& transport);

}  // namespace evowalk
