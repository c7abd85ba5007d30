#include "cli.hpp"

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>
#include <string_view>
#include <utility>

#include <bit>
#include <cmath>
#include <map>
#include <optional>
#include <vector>

#include "bench.hpp"
#include "error.hpp"
#include "job.hpp"
#include "json.hpp"
#include "lock.hpp"
#include "memory.hpp"
#include "metrics.hpp"
#include "run.hpp"
#include "runlog.hpp"
#include "sweep.hpp"
#include "sweep_points.hpp"
#include "text.hpp"
#include "trajectory.hpp"
#include "transport.hpp"

namespace evowalk {
namespace {

struct EvaluateArgs {
  std::string genome;
  std::string from;
  std::int64_t generation = -1;
  int island = -1;
  int index = -1;
  bool best = false;
  std::string job;
  bool json = false;
  std::string trajectory;
  std::int64_t every = 1;
  int scenario = -1;  // -1: every scenario
};

struct RunArgs {
  std::string job;
  std::string out;
  std::vector<std::string> set;
  bool restart = false;
  bool quiet = false;
  int only_point = -1;
  std::string summary_json;  // written by rank 0 once the run or sweep ends
};

struct CheckArgs {
  std::string job;
  std::vector<std::string> set;
  bool count_points = false;
};

struct InfoArgs {
  std::string path;
  bool json = false;
};

struct BenchArgs {
  std::string job;
  std::string genome;
  BenchOptions options;
  bool json = false;
};

Job job_or_defaults(const std::string& path) {
  if (!path.empty()) return load_job(path);
  Job job;
  job.path = "(defaults)";
  job.eval = default_settings();
  return job;
}

// The genome a command uses when none is given: the seed's defaults for the seed controller,
// otherwise the middle of every range (permutations in order).
Genome default_genome(const EvalSettings& s) {
  if (s.controller.kind == ControllerKind::kSeed) {
    Genome g = seed_default_genome();
    try {
      validate_genome(g, s.genes, "seed defaults");
      return g;
    } catch (const InputError&) {
      // The job narrowed a range past the seed's default: fall through to the midpoints.
    }
  }
  Genome g;
  for (int k = 0; k < s.genes.size(); ++k) {
    const Gene& gene = s.genes.genes[k];
    const PermutationBlock* block = s.genes.block_of(k);
    g.push_back(block != nullptr ? k - block->first : (gene.lower + gene.upper) / 2);
  }
  return g;
}

// The result as `evowalk evaluate` prints it: the verdict, then a line per metric (kMetrics).
void print_result(const EvalResult& r) {
  std::printf("%-19s%.6f%s\n", "fitness", r.fitness, r.valid ? "" : "  (invalid: blow-up)");
  std::printf("%-19s%s\n", "termination", termination_name(r.termination));
  bool legend = true;  // the leg names, after the first per-leg metric
  for (const Metric& m : kMetrics) {
    std::string line;
    if (m.real != nullptr) line = fmt::format("{:.{}f}", r.*m.real, m.digits);
    if (m.count != nullptr) line = fmt::format("{}", r.*m.count);
    if (m.legs != nullptr) line = fmt::format("{:.{}f}", fmt::join(r.*m.legs, " "), m.digits);
    if (std::string_view(m.unit) != "1") line += cat(" ", m.unit);
    if (m.legs != nullptr && std::exchange(legend, false)) {
      line += fmt::format(" ({})", fmt::join(kLegNames, ", "));
    }
    std::printf("%-19s%s\n", m.name, line.c_str());
  }
}

// The individual `evaluate --from` names: --index K, or --best (of a generation, island or run).
struct LoggedIndividual {
  Job job;
  Genome genome;
  Location where;
  std::uint64_t seed = 0;
  std::vector<double> scenario_fitness;  // as logged, one per scenario
};

LoggedIndividual from_log(const EvaluateArgs& args) {
  const RunInfo info = read_run_info(args.from);
  LoggedIndividual out{parse_job(info.job_text, args.from + " (job)"), {}, {}, info.seed, {}};
  const std::optional<std::int64_t> generation =
      args.generation >= 0 ? std::optional(args.generation) : std::nullopt;
  const std::optional<int> island = args.island >= 0 ? std::optional(args.island) : std::nullopt;
  if (args.index >= 0) {
    out.where.generation = generation.value_or(info.generations - 1);
    out.where.island = island.value_or(0);
    out.where.index = args.index;
    out.where.fitness = read_fitness(args.from, out.where.generation, out.where.island, args.index);
  } else {
    out.where = find_best(args.from, generation, island);
  }
  out.genome = read_genome(args.from, out.where.generation, out.where.island, out.where.index);
  if (info.scenarios == 1) {
    out.scenario_fitness = {out.where.fitness};
  } else {
    const GenerationRecord record = read_generation(args.from, out.where.generation);
    const std::ptrdiff_t row = std::ptrdiff_t{out.where.island} * info.population + out.where.index;
    for (int s = 0; s < info.scenarios; ++s) {
      out.scenario_fitness.push_back(record.scenario_results[row * info.scenarios + s].fitness);
    }
  }
  return out;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

int run_evaluate(const EvaluateArgs& args) {
  if (args.genome.empty() == args.from.empty()) {
    throw InputError("evaluate: give exactly one of --genome and --from");
  }
  if (!args.from.empty() && (args.index >= 0) == args.best) {
    throw InputError("evaluate --from: give exactly one of --index and --best");
  }
  if (!args.from.empty() && !args.job.empty()) {
    throw InputError("evaluate --from: the job comes from the log; --job cannot be combined");
  }
  Job job;
  Genome genome;
  std::optional<Location> logged;
  std::uint64_t from_log_seed = 0;
  std::vector<double> logged_scenarios;
  if (!args.from.empty()) {
    LoggedIndividual individual = from_log(args);
    job = std::move(individual.job);
    genome = std::move(individual.genome);
    logged = individual.where;
    from_log_seed = individual.seed;
    logged_scenarios = std::move(individual.scenario_fitness);
  } else {
    job = job_or_defaults(args.job);
    genome = parse_genome(args.genome, job.eval.genes, "--genome");
  }
  if (logged && !args.json) {
    std::printf("individual         generation %lld, island %d, index %d\n",
                static_cast<long long>(logged->generation), logged->island, logged->index);
    std::printf("genome             %s\n", format_genome(genome).c_str());
  }
  if (!args.trajectory.empty() && job.eval.task.function) {
    throw InputError(cat("--trajectory: the job's task is the function ",
                         function_kind_name(*job.eval.task.function),
                         ", which has no physics to record"));
  }
  if (!args.trajectory.empty()) {
    const auto dir = std::filesystem::absolute(args.trajectory).parent_path();
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(cat("--trajectory: directory '", dir.string(), "' does not exist"));
    }
  }
  const int count = job.eval.scenarios.count;
  if (args.scenario >= count) {
    throw InputError(cat("--scenario: ", args.scenario,
                         " is out of range: the job has scenarios 0 to ", count - 1));
  }
  // The scenarios of the individual's generation (the set every generation shares, if fixed).
  const std::uint64_t seed = logged ? from_log_seed : job.run.seed;
  const std::int64_t generation =
      logged ? logged->generation : std::max<std::int64_t>(0, args.generation);
  std::vector<Scenario> scenarios = scenario_set(job.eval, seed, generation);
  std::vector<int> chosen;
  for (int k = 0; k < count; ++k) {
    if (args.scenario < 0 || args.scenario == k) chosen.push_back(k);
  }
  TrajectoryRecorder recorder(args.every);
  const bool record = !args.trajectory.empty();
  const int recorded = chosen.front();  // the scenario a trajectory shows
  std::vector<EvalResult> results;
  for (int k : chosen) {
    const bool observe = record && k == recorded;
    results.push_back(evaluate(job.eval, genome, scenarios[k], observe ? &recorder : nullptr));
  }
  // Every scenario evaluated: their aggregate is the individual's result; one: its own.
  const EvalResult r =
      args.scenario < 0 ? aggregate_results(job.eval.scenarios, results) : results.front();
  if (record) {
    recorder.write(args.trajectory, job.eval, resolved_toml(job), genome, scenarios[recorded],
                   results.front());
  }
  const double expected = !logged             ? 0
                          : args.scenario < 0 ? logged->fitness
                                              : logged_scenarios[args.scenario];
  bool reproduced = logged && same_bits(expected, r.fitness);
  std::vector<bool> scenario_reproduced;
  for (std::size_t j = 0; j < results.size(); ++j) {
    const auto k = chosen[j];
    scenario_reproduced.push_back(logged && same_bits(logged_scenarios[k], results[j].fitness));
    reproduced = reproduced && scenario_reproduced.back();
  }
  if (args.json) {
    // The result's own object, extended with the scenarios and the check against the log.
    nlohmann::ordered_json json = result_json(r);
    if (count > 1) {
      auto& list = json["scenarios"] = nlohmann::ordered_json::array();
      for (std::size_t j = 0; j < results.size(); ++j) {
        nlohmann::ordered_json entry = {{"scenario", chosen[j]},
                                        {"fitness", json_number(results[j].fitness)}};
        if (logged) {
          entry["logged_fitness"] = json_number(logged_scenarios[chosen[j]]);
          entry["reproduced"] = static_cast<bool>(scenario_reproduced[j]);
        }
        list.push_back(std::move(entry));
      }
    }
    if (logged) {
      json["logged_fitness"] = json_number(expected);
      json["reproduced"] = reproduced;
    }
    std::printf("%s\n", json.dump().c_str());
  } else {
    if (count > 1) {
      for (std::size_t j = 0; j < results.size(); ++j) {
        const Scenario& scenario = scenarios[chosen[j]];
        std::printf("scenario %-9d fitness %.6f  (friction x%.3f, mass x%.3f)%s\n", chosen[j],
                    results[j].fitness, scenario.friction_scale, scenario.mass_scale,
                    !logged                  ? ""
                    : scenario_reproduced[j] ? "  reproduced"
                                             : "  NOT reproduced");
      }
      std::printf("%s\n", args.scenario < 0 ? cat("aggregate          ",
                                                  aggregate_name(job.eval.scenarios.aggregate),
                                                  " over ", count, " scenarios:")
                                                  .c_str()
                                            : cat("scenario ", args.scenario, " alone:").c_str());
    }
    print_result(r);
    if (logged) {
      std::printf("logged fitness     %.17g (%s)\n", expected,
                  reproduced ? "reproduced bit for bit" : "NOT reproduced");
    }
    if (record) {
      std::printf("trajectory         %s (%lld frames%s)\n", args.trajectory.c_str(),
                  static_cast<long long>(recorder.frames()),
                  count > 1 ? cat(", scenario ", recorded).c_str() : "");
    }
  }
  return logged && !reproduced ? 1 : 0;
}

int run_sweep_command(const Job& job, const RunArgs& args, const std::string& command_line,
                      Transport& transport) {
  SweepOptions options;
  options.out = args.out;
  options.restart = args.restart;
  options.quiet = args.quiet;
  options.command_line = command_line;
  if (args.only_point >= 0) options.only_point = args.only_point;
  const SweepSummary s = run_sweep(job, options, transport);
  if (transport.rank() != 0) return s.failed > 0 ? 1 : 0;
  const int ranks_per_run = options.only_point ? transport.size() : job.sweep.ranks_per_run;
  if (!args.summary_json.empty()) {
    write_atomically(args.summary_json,
                     sweep_summary_json(s, transport.size(), ranks_per_run).dump(2) + "\n");
  }
  const int not_run = s.points - s.complete - s.stopped - s.failed - s.elsewhere;
  std::fprintf(
      stderr,
      "evowalk: sweep %s: %d point(s) %s: %d complete, %d stopped, %d failed%s%s\n"
      "evowalk: %.1f s for the sweep, %.1f s for its points one after another, on %d "
      "rank(s) in groups of %d\n"
      "evowalk: manifest: %s/manifest.json (evowalk info %s)\n",
      s.dir.c_str(), s.points, options.only_point ? "run" : "in all", s.complete, s.stopped,
      s.failed, s.elsewhere > 0 ? cat(", ", s.elsewhere, " run by another launch").c_str() : "",
      not_run > 0 ? cat(", ", not_run, " left for the next launch").c_str() : "", s.wall_seconds,
      s.point_seconds, transport.size(), ranks_per_run, s.dir.c_str(), s.dir.c_str());
  return s.failed > 0 ? 1 : 0;
}

// Refuses a job that would not fit in memory (a sweep: its largest point), before anything is
// created or written. Every rank decides for its own node, and all refuse together.
void check_run_memory(const Job& job, const RunArgs& args, Transport& transport) {
  std::string refusal;
  try {
    const MemoryLimit limit = memory_limit(transport.ranks_sharing_memory());
    if (!job.sweep.enabled) {
      const int threads = memory_threads(job, transport.ranks_on_node());
      check_memory(estimate_memory(job, transport.size(), threads), limit, args.job);
    } else {
      std::vector<SweepPoint> points = sweep_points(job);
      if (args.only_point >= 0) {
        // A point the sweep does not have is refused by run_sweep.
        points = args.only_point < std::ssize(points)
                     ? std::vector<SweepPoint>{std::move(points[args.only_point])}
                     : std::vector<SweepPoint>{};
      }
      const int ranks = args.only_point >= 0 ? transport.size()
                                             : std::min(job.sweep.ranks_per_run, transport.size());
      if (!points.empty()) {
        const SweepMemory m = estimate_sweep_memory(points, ranks, transport.ranks_on_node());
        check_memory(m.estimate, limit, cat(args.job, ": sweep point ", m.point, " (", m.dir, ")"));
      }
    }
  } catch (const InputError& e) {
    refusal = e.what();
  }
  if (transport.any(!refusal.empty())) {
    throw InputError(!refusal.empty() ? refusal
                                      : cat(args.job,
                                            ": does not fit the memory of another rank's node "
                                            "(evowalk check there shows its estimate and limit)"));
  }
}

int run_run(const RunArgs& args, const std::string& command_line, Transport& transport) {
  const Job job = load_job(args.job, args.set);
  if (!args.summary_json.empty()) {
    // Refused before anything runs, so that a typo cannot lose a finished run's figures.
    const auto dir = std::filesystem::absolute(args.summary_json).parent_path();
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(cat("--summary-json: directory '", dir.string(), "' does not exist"));
    }
  }
  check_run_memory(job, args, transport);
  if (job.sweep.enabled) return run_sweep_command(job, args, command_line, transport);
  if (args.only_point >= 0) {
    throw InputError(cat("--only-point: ", args.job, " has no [sweep] table; it is a single run"));
  }
  RunOptions options;
  options.out = args.out;
  options.restart = args.restart;
  options.quiet = args.quiet;
  options.command_line = command_line;
  const RunSummary s = run_job(job, options, transport);
  if (transport.rank() != 0) return 0;
  if (!args.summary_json.empty()) {
    write_atomically(args.summary_json, run_summary_json(job, s).dump(2) + "\n");
  }
  if (s.already_complete) {
    std::fprintf(stderr,
                 "evowalk: %s is complete (%lld generations); nothing to do "
                 "(--restart starts over)\n",
                 s.path.c_str(), static_cast<long long>(s.generations));
    return 0;
  }
  const RunTimings& t = s.timings;
  const double ran = static_cast<double>(std::max<std::int64_t>(s.generations_run, 1));
  const std::int64_t resumed = s.generations - s.generations_run;
  const std::string range = s.generations == 1
                                ? std::string("1 generation (0")
                                : cat(s.generations, " generations (0 to ", s.generations - 1);
  const std::string generations =
      s.generations == 0 ? std::string("no generation")
      : resumed > 0 ? cat(range, "; ", resumed, " from the log, ", s.generations_run, " run now)")
                    : cat(range, ")");
  const std::string evaluations = resumed > 0
                                      ? cat(s.evaluations, " evaluations now (",
                                            s.evaluations + s.evaluations_before, " in all)")
                                      : cat(s.evaluations, " evaluations");
  const std::string budget =
      job.run.evaluations > 0 ? cat(" of a budget of ", job.run.evaluations) : std::string();
  const double wall = std::max(s.wall_seconds, 1e-9);
  auto ms = [&](double seconds) { return 1000 * seconds / ran; };
  // A function task's fitness, -f, is small near the optimum: significant digits, not decimals.
  const std::string best = job.eval.task.function ? fmt::format("{:.6g}", s.best_fitness)
                                                  : fmt::format("{:.6f}", s.best_fitness);
  std::fprintf(
      stderr,
      "evowalk: %s after %s, %s%s, %.1f s; best fitness %s%s\n"
      "evowalk: %lld steps simulated, %.0f steps/s\n"
      "evowalk: per generation on rank 0: evaluation %.1f ms, waiting for other ranks "
      "%.2f ms, gather %.3f ms (%.1f kB in), migration %.3f ms, log write %.2f ms "
      "(%.2f ms on the writer thread, behind the loop; %.1f ms at the end), breeding %.2f ms, stop "
      "check %.3f ms\n"
      "evowalk: migration + gather + write %.2f%% of wall time; all but evaluation "
      "%.2f%%; peak memory %.1f MB\n"
      "evowalk: log: %s%s\n",
      run_status_name(s.status), generations.c_str(), evaluations.c_str(), budget.c_str(),
      s.wall_seconds, best.c_str(),
      s.best_fitness >= job.run.fitness_threshold ? " (threshold reached)" : "",
      static_cast<long long>(t.steps), static_cast<double>(t.steps) / wall, ms(t.evaluation),
      ms(t.waiting), ms(t.gather), static_cast<double>(t.gathered_bytes) / ran / 1000,
      ms(t.migration), ms(t.write), ms(t.writer), 1000 * t.write_final, ms(t.breeding),
      ms(t.stop_check), 100 * (t.migration + t.gather + t.write + t.write_final) / wall,
      100 * (1 - t.evaluation / wall), static_cast<double>(s.peak_rss_kb) / 1024, s.path.c_str(),
      s.status == RunStatus::kStopped ? " (stopped: run the same command to resume)" : "");
  if (s.given_up_generation >= 0) {
    std::fprintf(stderr,
                 "evowalk: generation %lld was being evaluated when the stop came: given up, not "
                 "logged; a resume evaluates it again\n",
                 static_cast<long long>(s.given_up_generation));
  }
  if (s.writer_rank_from >= 0) {
    std::fprintf(stderr,
                 "evowalk: from generation %lld on, rank 0 wrote the log and left the "
                 "evaluations to the other ranks (parallel.writer_rank)\n",
                 static_cast<long long>(s.writer_rank_from));
  }
  return 0;
}

// `check`'s lines on a budget of evaluations: how the run ends, and whether run.generations
// keeps it from spending its budget.
void print_budget(const Job& job) {
  const RunConfig& run = job.run;
  std::printf(
      "# budget: run.evaluations = %lld; the run ends with the generation that reaches it, "
      "evaluated whole, unless run.fitness_threshold or run.generations ends it first\n",
      static_cast<long long>(run.evaluations));
  const std::int64_t most = std::int64_t{job.islands.count} * job.island.population *
                            job.eval.scenarios.count * run.generations;
  if (most < run.evaluations) {
    std::printf(
        "# warning: run.generations = %d ends the run before its budget is spent (at most %lld "
        "evaluations); leave run.generations out to let the budget decide\n",
        run.generations, static_cast<long long>(most));
  }
}

int run_check(const CheckArgs& args) {
  const Job job = load_job(args.job, args.set);
  const std::size_t count = job.sweep.enabled ? sweep_point_count(job.sweep) : 1;
  if (args.count_points) {
    std::printf("%zu\n", count);
    return 0;
  }
  // Every point is validated (and listed) only when asked for more than their number.
  const std::vector<SweepPoint> points =
      job.sweep.enabled ? sweep_points(job) : std::vector<SweepPoint>{};
  // One rank alone on this machine (a sweep: a group of sweep.ranks_per_run), refused as `run`
  // refuses it.
  const MemoryLimit limit = memory_limit(1);
  std::string at;
  MemoryEstimate memory;
  if (job.sweep.enabled) {
    SweepMemory m = estimate_sweep_memory(points, job.sweep.ranks_per_run, 1);
    check_memory(m.estimate, limit, cat(args.job, ": sweep point ", m.point, " (", m.dir, ")"));
    at = cat(" at point ", m.point, " (", m.dir, "), the most of any point");
    memory = std::move(m.estimate);
  } else {
    memory = estimate_memory(job, 1, memory_threads(job, 1));
    check_memory(memory, limit, args.job);
  }
  std::printf("# %s: valid; sweep points: %zu\n", args.job.c_str(), count);
  std::printf("# memory per rank: %s%s; limit %s (%s)\n", memory_summary(memory).c_str(),
              at.c_str(), format_bytes(limit.bytes).c_str(), limit.source.c_str());
  std::string terms;
  for (const MemoryTerm& term : memory.terms) {
    terms += cat(terms.empty() ? "" : "; ", term.name, " ", format_bytes(term.bytes));
  }
  std::printf("# memory terms: %s\n", terms.c_str());
  if (job.run.evaluations > 0) print_budget(job);
  if (job.sweep.enabled) {
    std::string shape;
    for (const auto& axis : job.sweep.axes) {
      shape += cat(axis.values.size(), " value(s) of ", axis.key, " x ");
    }
    std::printf("# %s%d repeat(s), %d rank(s) per run; the job of every point is this one with:\n",
                shape.c_str(), job.sweep.repeats, job.sweep.ranks_per_run);
    for (const auto& point : points) {
      std::printf("#   point %d: %s (seed %llu)\n", point.index, point.dir.c_str(),
                  static_cast<unsigned long long>(point.job.run.seed));
    }
  }
  std::printf("%s", resolved_toml(job, ResolvedKeys::kEveryKey).c_str());
  return 0;
}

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
  std::printf("evowalk:      %s (%s)\n", info.evowalk_version.c_str(), info.git_commit.c_str());
  return 0;
}

int run_bench_command(const BenchArgs& args) {
  const Job job = job_or_defaults(args.job);
  const Genome genome = args.genome.empty() ? default_genome(job.eval)
                                            : parse_genome(args.genome, job.eval.genes, "--genome");
  const BenchReport report = run_bench(job.eval, genome, args.options);
  std::fputs(format_bench(report, args.json).c_str(), stdout);
  return 0;
}

}  // namespace

int run_cli(int argc, char** argv) {
  CLI::App app{"evowalk: evolve quadruped gaits with an island-model genetic algorithm"};
  app.require_subcommand(1);
  app.set_version_flag("--version",
                       cat("evowalk ", EVOWALK_VERSION, " (", EVOWALK_GIT_COMMIT, ")"));

  EvaluateArgs eval_args;
  CLI::App* evaluate_cmd =
      app.add_subcommand("evaluate", "Evaluate one genome once and print fitness and metrics");
  evaluate_cmd->add_option("--genome", eval_args.genome,
                           "Comma-separated gene values, in the controller's gene order");
  evaluate_cmd->add_option("--from", eval_args.from,
                           "A run.h5: evaluate a logged individual with the logged job");
  evaluate_cmd
      ->add_option("--generation", eval_args.generation,
                   "With --from: the generation (default: the last; with --best: all); with "
                   "--genome: the generation whose scenarios to use (default 0)")
      ->check(CLI::NonNegativeNumber);
  evaluate_cmd->add_option("--island", eval_args.island, "With --from: the island")
      ->check(CLI::NonNegativeNumber);
  evaluate_cmd->add_option("--index", eval_args.index, "With --from: the individual's index")
      ->check(CLI::NonNegativeNumber);
  evaluate_cmd->add_flag("--best", eval_args.best, "With --from: the best individual logged");
  evaluate_cmd->add_option("--job", eval_args.job, "Job file (TOML); defaults if omitted");
  evaluate_cmd->add_flag("--json", eval_args.json, "Print the result as one JSON object");
  evaluate_cmd->add_option("--trajectory", eval_args.trajectory,
                           "Write the pose of every body to this HDF5 file");
  evaluate_cmd
      ->add_option("--scenario", eval_args.scenario,
                   "Evaluate this scenario of the job's set alone (default: all, aggregated; a "
                   "trajectory records the first evaluated)")
      ->check(CLI::NonNegativeNumber);
  evaluate_cmd
      ->add_option("--trajectory-every", eval_args.every, "Record every n-th step (default 1)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));

  RunArgs run_args;
  CLI::App* run_cmd =
      app.add_subcommand("run", "Run the job's genetic algorithm, logging to run.h5");
  run_cmd->add_option("job", run_args.job, "Job file (TOML)")->required();
  run_cmd->add_option("--out", run_args.out, "Output directory (default: the job's run.output)")
      ->check(CLI::Validator(
          [](const std::string& dir) {
            return dir.empty() ? std::string("expected a directory, got an empty string")
                               : std::string();
          },
          "DIR"));
  run_cmd->add_option("--set", run_args.set, "Override a job key: --set ga.mutation_rate=0.1");
  run_cmd->add_flag("--restart", run_args.restart, "Start over, even if the run is complete");
  run_cmd->add_flag("--quiet", run_args.quiet, "No progress line per generation");
  run_cmd->add_option("--summary-json", run_args.summary_json,
                      "Write the run's (or the sweep's) summary to this file as JSON when it ends");
  run_cmd
      ->add_option("--only-point", run_args.only_point,
                   "Sweeps: run only point K (0-based, as `check` lists them), for job arrays")
      ->check(CLI::NonNegativeNumber);

  CheckArgs check_args;
  CLI::App* check_cmd =
      app.add_subcommand("check", "Validate a job and print it resolved, running nothing");
  check_cmd->add_option("job", check_args.job, "Job file (TOML)")->required();
  check_cmd->add_option("--set", check_args.set, "Override a job key: --set ga.mutation_rate=0.1");
  check_cmd->add_flag("--count-points", check_args.count_points,
                      "Print only the number of points (1 for a job without [sweep])");

  InfoArgs info_args;
  CLI::App* info_cmd =
      app.add_subcommand("info", "Summarise a run (RUN.h5) or a sweep (its directory)");
  info_cmd->add_option("path", info_args.path, "A run.h5 or a sweep directory")->required();
  info_cmd->add_flag("--json", info_args.json, "Print the summary as one JSON object");

  BenchArgs bench_args;
  CLI::App* bench_cmd = app.add_subcommand(
      "bench", "Measure evaluation throughput against raw Bullet stepping of the same world");
  bench_cmd->add_option("--job", bench_args.job, "Job file (TOML); defaults if omitted");
  bench_cmd->add_option("--genome", bench_args.genome,
                        "Genome to evaluate (default: the seed's defaults)");
  bench_cmd->add_option("--steps", bench_args.options.steps, "Steps per single-world measurement")
      ->check(CLI::Range(10, 100000000));
  bench_cmd->add_option("--repeats", bench_args.options.repeats, "Repeats per figure (median)")
      ->check(CLI::Range(1, 1000));
  bench_cmd->add_option("--batch", bench_args.options.batch, "Genomes per throughput batch")
      ->check(CLI::Range(1, 1000000));
  bench_cmd
      ->add_option("--batch-steps", bench_args.options.batch_steps,
                   "Steps per episode in the throughput batch")
      ->check(CLI::Range(10, 100000000));
  bench_cmd->add_option("--threads", bench_args.options.threads, "Threads (default: all)")
      ->check(CLI::Range(0, 4096));
  bench_cmd->add_flag("--json", bench_args.json, "Print the figures as one JSON object");

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    release_stop_handlers();
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    release_stop_handlers();
    app.exit(e);
    return 2;
  }
  // Only `run` stops gracefully; every other command ends on a stop signal as usual.
  if (!*run_cmd) release_stop_handlers();

  try {
    if (*evaluate_cmd) return run_evaluate(eval_args);
    if (*run_cmd) {
      std::string command_line;
      for (int i = 0; i < argc; ++i) command_line += cat(i > 0 ? " " : "", argv[i]);
      if (!launched_by_mpi()) {
        SerialTransport serial;
        return run_run(run_args, command_line, serial);
      }
      MpiTransport mpi(&argc, &argv);
      try {
        return run_run(run_args, command_line, mpi);
      } catch (const InputError& e) {
        // Every rank reads the same job and log, so every rank sees the same bad input.
        if (mpi.rank() == 0) std::fprintf(stderr, "evowalk: error: %s\n", e.what());
        return 2;
      } catch (const std::exception& e) {
        // Possibly seen by this rank alone, while the others wait in a collective: end them all.
        std::fprintf(stderr, "evowalk: failed on rank %d: %s\n", mpi.rank(), e.what());
        MpiTransport::abort(1);
      }
    }
    if (*check_cmd) return run_check(check_args);
    if (*info_cmd) return run_info(info_args);
    if (*bench_cmd) return run_bench_command(bench_args);
  } catch (const InputError& e) {
    std::fprintf(stderr, "evowalk: error: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "evowalk: failed: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evowalk: failed: %s\n", e.what());
    return 1;
  }
  return 2;
}

}  // namespace evowalk
