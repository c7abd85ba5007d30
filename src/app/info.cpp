#include "info.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <vector>

#include "adapt.hpp"
#include "adapt_log.hpp"
#include "error.hpp"
#include "job.hpp"
#include "json.hpp"
#include "lock.hpp"
#include "memory.hpp"
#include "run.hpp"
#include "runlog.hpp"
#include "sweep.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

std::string fitness_text(std::optional<double> f) { return f ? cat(*f) : "-"; }

// The memory estimate of the job a log holds, for the ranks and threads its provenance records;
// null if the job cannot be read (a log of an older evowalk may hold keys this one refuses).
nlohmann::ordered_json logged_memory_json(const std::string& path, const RunInfo& info) {
  try {
    const Job job = parse_job(info.job_text, path + " (job)");
    int ranks = 1;
    int threads = memory_threads(job, 1);
    const auto provenance = nlohmann::json::parse(info.provenance_json, nullptr, false);
    if (provenance.is_object()) {
      const auto count = [&](const char* key, int fallback) {
        const auto it = provenance.find(key);
        return it != provenance.end() && it->is_number_integer() && it->get<int>() >= 1
                   ? it->get<int>()
                   : fallback;
      };
      ranks = count("ranks", ranks);
      threads = count("threads", threads);
    }
    return memory_json(estimate_memory(job, ranks, threads));
  } catch (const InputError&) {
    return nullptr;
  }
}

// The largest memory estimate over a stored sweep's points, with the point it is for.
nlohmann::ordered_json sweep_memory_json(const StoredSweep& sweep) {
  if (sweep.points.empty()) return nullptr;
  const SweepMemory m = estimate_sweep_memory(sweep.points, sweep.job.sweep.ranks_per_run, 1);
  nlohmann::ordered_json json = memory_json(m.estimate);
  json["point"] = m.point;
  json["dir"] = m.dir;
  return json;
}

// "done/limit", or "done" where there is no limit (0).
std::string planned(std::int64_t done, std::int64_t limit) {
  return limit > 0 ? cat(done, "/", limit) : cat(done);
}

// A run's limit on generations, 0 where its budget alone decides (the default it then has).
std::int64_t generation_limit(const RunConfig& run) {
  return run.evaluations > 0 && run.generations == kMaxGenerations ? 0 : run.generations;
}

}  // namespace

int run_info(const InfoArgs& args) {
  if (std::filesystem::is_directory(args.path)) {
    const StoredSweep sweep = read_sweep_dir(args.path);
    if (args.json) {
      nlohmann::ordered_json json = sweep_info_json(args.path, sweep);
      json["memory_estimate"] = sweep_memory_json(sweep);
      std::printf("%s\n", json.dump(2).c_str());
      return 0;
    }
    std::printf("sweep %s: %zu points\n", sweep.job.run.name.c_str(), sweep.points.size());
    std::printf("%-6s %-9s %-12s %-10s %-12s %-9s %s\n", "point", "status", "generations", "best",
                "evaluations", "wall_s", "path");
    std::map<std::string, int> totals;
    for (std::size_t k = 0; k < sweep.points.size(); ++k) {
      const PointState& s = sweep.states[k];
      ++totals[s.status];
      std::printf(
          "%-6d %-9s %-12s %-10s %-12s %-9.1f %s%s\n", sweep.points[k].index, s.status.c_str(),
          planned(s.generations, generation_limit(sweep.points[k].job.run)).c_str(),
          fitness_text(s.best_fitness).substr(0, 8).c_str(),
          planned(s.evaluations, sweep.points[k].job.run.evaluations).c_str(), s.wall_seconds,
          sweep.points[k].dir.c_str(), s.error.empty() ? "" : cat("  ", s.error).c_str());
    }
    std::string line;
    for (const auto& [status, n] : totals) line += cat(line.empty() ? "" : ", ", n, " ", status);
    std::printf("%s\n", line.c_str());
    return 0;
  }
  if (is_adapt_log(args.path)) return print_adapt_info(args.path, args.json);
  const RunInfo info = read_run_info(args.path);
  std::string status = info.status;
  std::string writer;
  const std::string parent = std::filesystem::path(args.path).parent_path().string();
  const std::string dir = parent.empty() ? "." : parent;
  // A writer that failed recorded why in its lock file, also where the disk was too full for it
  // to mark the log failed.
  const std::string failure = recorded_failure(dir).value_or("");
  if (info.status == "running") {
    // The lock beside the log tells a live writer from one that was killed, or that failed.
    const std::optional<LockHolder> holder = lock_holder(dir);
    if (holder) {
      writer = holder->text();
    } else {
      status = failure.empty() ? "interrupted" : "failed";
    }
  }
  if (args.json) {
    nlohmann::ordered_json json = run_info_json(args.path, info, status, writer);
    json["failure"] = failure;
    json["memory_estimate"] = logged_memory_json(args.path, info);
    std::printf("%s\n", json.dump(2).c_str());
    return 0;
  }
  std::string status_text = status;
  if (!writer.empty()) status_text = cat("running (written by ", writer, ")");
  if (status == "interrupted") {
    status_text =
        "interrupted (logged as running, but no process writes it: it was killed; run the same "
        "command to resume it)";
  }
  if (status == "failed" && !failure.empty()) {
    status_text = cat("failed ", failure);
  }
  std::printf("run:          %s\n", args.path.c_str());
  std::printf("status:       %s\n", status_text.c_str());
  std::printf("generations:  %lld\n", static_cast<long long>(info.generations));
  std::printf(
      "best fitness: %s\n",
      fitness_text(std::isnan(info.best_fitness) ? std::nullopt : std::optional(info.best_fitness))
          .c_str());
  const RunConfig limits = run_limits(info.job_text);
  std::string budget;
  if (limits.evaluations > 0) {
    const std::int64_t left = limits.evaluations - info.evaluations;
    budget = cat(" of a budget of ", limits.evaluations,
                 left > 0 ? cat(" (", left, " left)")
                          : std::string(" (spent; its last generation is evaluated whole)"));
  }
  std::printf("evaluations:  %lld%s\n", static_cast<long long>(info.evaluations), budget.c_str());
  const char* limit = reached_limit(limits, info.best_fitness, info.evaluations, info.generations);
  if (status == "complete" && *limit != '\0') {
    std::printf("ended by:     run.%s\n", limit);
  }
  std::printf("wall time:    %.1f s\n", info.wall_seconds);
  std::printf("islands:      %d x %d walkers, %d genes, seed %llu\n", info.islands, info.population,
              info.genes, static_cast<unsigned long long>(info.seed));
  if (info.genome_policy != "all") {
    std::printf("genomes:      log.genomes = \"%s\" (%s)\n", info.genome_policy.c_str(),
                info.genome_policy == "keys"
                    ? "stored where the state cannot regenerate them"
                    : "stored for each island's elites and each generation's best only");
  }
  if (info.state_policy != "all") {
    std::printf(
        "states:       log.state = \"%s\" (the algorithm's, for the latest generations "
        "only)\n",
        info.state_policy.c_str());
  }
  std::printf("evowalk:      %s (%s)\n", info.evowalk_version.c_str(), info.git_commit.c_str());
  return 0;
}

}  // namespace evowalk
