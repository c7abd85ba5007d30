#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "job.hpp"
#include "sweep_points.hpp"
#include "transport.hpp"

namespace evowalk {

struct SweepOptions {
  std::string out;  // output directory; empty: the job's run.output
  bool restart = false;
  bool quiet = false;
  std::string command_line;
  std::optional<int> only_point;  // run this point alone (for job arrays)
};

// What a point's directory holds, read from its files.
struct PointState {
  // pending, running, complete, stopped, failed, or interrupted (logged as running, but its
  // writer is gone: killed; the next launch resumes it)
  std::string status = "pending";
  std::int64_t generations = 0;
  std::optional<double> best_fitness;
  std::int64_t evaluations = 0;
  double wall_seconds = 0;
  std::string error;     // for a failed point
  std::string job_text;  // the resolved job its log holds, if it has one
};

struct SweepSummary {
  std::string dir;  // OUT/<sweep name>
  int points = 0;   // run by this call: all of them, or the one --only-point names
  int complete = 0;
  int stopped = 0;
  int failed = 0;
  int elsewhere = 0;         // skipped: another launch sharing the sweep was running them
  double wall_seconds = 0;   // of the whole sweep, from the first check to the last point
  double point_seconds = 0;  // the wall times of the points this call ran, summed
  // How the groups took their points: from a count they share (else each every n-th in turn),
  // how often, and how long taking one took, summed over every take and at most.
  bool shared_queue = true;
  int queue_takes = 0;
  double queue_seconds = 0, queue_max_seconds = 0;
};

// Runs the points of a sweep job. The ranks are split into groups of sweep.ranks_per_run; each
// group runs its share of the points not yet complete one after another (longest first, by the
// estimated cost of each point). A point's log depends only on the point, never on its group.
// Interrupted points are resumed; a point that fails is marked failed
// with its error and the others go on. OUT/<name>/ holds the job as given (job.toml, set.txt),
// manifest.json, and one directory per point.
SweepSummary run_sweep(const Job& job, const SweepOptions& options, Transport& world);

// The state of the point whose directory is `dir`.
PointState point_state(const std::string& dir);

// The points of the sweep stored in `dir` (its job.toml and set.txt), each with its state.
struct StoredSweep {
  Job job;
  std::vector<SweepPoint> points;
  std::vector<PointState> states;
};
StoredSweep read_sweep_dir(const std::string& dir);

// Writes `text` beside `path` and renames it into place: readers never see half a file, and
// several processes writing the same file (job array tasks) never interleave. Throws
// std::runtime_error naming the file if it cannot be written.
void write_atomically(const std::filesystem::path& path, const std::string& text);

// manifest.json of a sweep: every point with its parameters, path, status and results.
std::string manifest_json(const Job& job, const std::vector<SweepPoint>& points,
                          const std::vector<PointState>& states);

}  // namespace evowalk
