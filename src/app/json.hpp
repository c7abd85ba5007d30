#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "bench.hpp"
#include "episode.hpp"
#include "memory.hpp"
#include "run.hpp"
#include "runlog.hpp"
#include "sweep.hpp"

namespace evowalk {

// A number as JSON: null if it is not finite (JSON has no infinities or NaN).
inline nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}

// The result as a JSON object (non-finite numbers as null): the verdict, then every metric
// (kMetrics); and that object's text, as `evaluate --json` and a trajectory's `result` hold it.
nlohmann::ordered_json result_json(const EvalResult& result);
std::string to_json(const EvalResult& result);

// The figures of `bench --json` (non-finite numbers as null); the job's terrain and its step cost
// only where the job has a scenario of its own.
nlohmann::ordered_json bench_json(const BenchReport& report);

// What `run --summary-json` writes for a single run: the figures of the summary lines (status,
// generations, evaluations, best fitness, wall time, steps, peak memory) and the time per
// generation of each part of the loop on rank 0, in ms.
nlohmann::ordered_json run_summary_json(const Job& job, const RunSummary& summary);

// What `run --summary-json` writes for a sweep: its points by outcome and its wall time, on
// `ranks` ranks in groups of `ranks_per_run`.
nlohmann::ordered_json sweep_summary_json(const SweepSummary& summary, int ranks,
                                          int ranks_per_run);

// What `info --json` prints for a run log; `status` as `info` resolves it (running,
// interrupted, complete, stopped or failed) and `writer` the live writer ("" if none).
nlohmann::ordered_json run_info_json(const std::string& path, const RunInfo& info,
                                     const std::string& status, const std::string& writer);

// What `info --json` prints for a sweep directory: every point's state and the totals.
nlohmann::ordered_json sweep_info_json(const std::string& dir, const StoredSweep& sweep);

// A memory estimate (`check`, `info --json`): its total and largest term, the ranks and threads
// it is for, and every term, in bytes.
nlohmann::ordered_json memory_json(const MemoryEstimate& estimate);

}  // namespace evowalk
