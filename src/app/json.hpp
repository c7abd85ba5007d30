#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "episode.hpp"
#include "memory.hpp"
#include "run.hpp"
#include "runlog.hpp"
#include "sweep.hpp"

namespace evowalk {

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
