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

#include "adapt.hpp"
#include "error.hpp"
#include "evaluate.hpp"
#include "info.hpp"
#include "job.hpp"
#include "json.hpp"
#include "memory.hpp"
#include "problem.hpp"
#include "run.hpp"
#include "sweep.hpp"
#include "sweep_points.hpp"
#include "text.hpp"
#include "transport.hpp"

namespace evowalk {
namespace {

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
  const std::string best = problem_of(job.eval.task).fitness_digits() == FitnessDigits::kSignificant
                               ? fmt::format("{:.6g}", s.best_fitness)
                               : fmt::format("{:.6f}", s.best_fitness);
  std::fprintf(
      stderr,
      "evowalk: %s after %s, %s%s, %.1f s; best fitness %s%s\n"
      "evowalk: %lld steps simulated, %.0f steps/s\n"
      "evowalk: per generation on rank 0: evaluation %.1f ms, waiting for other ranks "
      "%.2f ms, gather %.3f ms (%.1f kB in), migration %.3f ms, log write %.2f ms "
      "(%.2f ms on the writer thread, behind the loop; %.1f ms at the end), breeding %.2f ms, "
      "sharing bred islands %.3f ms (%.3f waiting, %.3f in transfer, %.3f unpacking, %.1f kB "
      "in), stop check %.3f ms\n"
      "evowalk: migration + gather + sharing + write %.2f%% of wall time; all but evaluation "
      "%.2f%%; peak memory %.1f MB\n"
      "evowalk: log: %s%s\n",
      run_status_name(s.status), generations.c_str(), evaluations.c_str(), budget.c_str(),
      s.wall_seconds, best.c_str(),
      s.best_fitness >= job.run.fitness_threshold ? " (threshold reached)" : "",
      static_cast<long long>(t.steps), static_cast<double>(t.steps) / wall, ms(t.evaluation),
      ms(t.waiting), ms(t.gather), static_cast<double>(t.gathered_bytes) / ran / 1000,
      ms(t.migration), ms(t.write), ms(t.writer), 1000 * t.write_final, ms(t.breeding),
      ms(t.sharing), ms(t.sharing_wait), ms(t.sharing_transfer), ms(t.sharing_unpack),
      static_cast<double>(t.shared_bytes) / ran / 1000, ms(t.stop_check),
      100 * (t.migration + t.gather + t.sharing + t.write + t.write_final) / wall,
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
      ->add_option("--scenarios", eval_args.scenarios,
                   "Evaluate on this many held-out scenarios instead of the job's own (with "
                   "--scenario-seed): fixed scenarios of the job's kind, never met in training")
      ->check(CLI::Range(1, 10'000));
  evaluate_cmd
      ->add_option("--scenario-seed", eval_args.scenario_seed,
                   "With --scenarios: the seed that keys the held-out set (not the run's)")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 62));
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
  CLI::App* info_cmd = app.add_subcommand(
      "info", "Summarise a run (RUN.h5), a sweep (its directory) or an adaptation (ADAPT.h5)");
  info_cmd->add_option("path", info_args.path, "A run.h5, a sweep directory or an adaptation's log")
      ->required();
  info_cmd->add_flag("--json", info_args.json, "Print the summary as one JSON object");

  BenchArgs bench_args;
  CLI::App* bench_cmd = app.add_subcommand(
      "bench", "Measure evaluation throughput against raw Bullet stepping of the same world");
  bench_cmd->add_option("--job", bench_args.job, "Job file (TOML); defaults if omitted");
  bench_cmd->add_option("--set", bench_args.set,
                        "Override a job key: --set controller.kind='\"mlp\"'");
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

  AdaptArgs adapt_args;
  CLI::App* adapt_cmd = app.add_subcommand(
      "adapt", "Adapt a damaged walker with a behaviour map (Intelligent Trial and Error)");
  adapt_cmd->add_option("map", adapt_args.map, "The map: a MAP-Elites run's run.h5");
  adapt_cmd
      ->add_option(
          "--damage", adapt_args.damage,
          "The damage: KIND[,key=value...] of [damage] (missing_lower, locked, weak, "
          "short or none; leg, joint, angle, fraction), e.g. locked,leg=hind_left,angle=30")
      ->type_name("SPEC");
  adapt_cmd->add_option("--set", adapt_args.set,
                        "Override another key of the map's job for the damaged walker's world");
  adapt_cmd
      ->add_option("--method", adapt_args.method,
                   "ite (the map and a Gaussian process), best (the map's best, unadapted), "
                   "random (elites drawn from the map) or ga (the GA from scratch)")
      ->capture_default_str();
  adapt_cmd->add_option("--trials", adapt_args.trials, "The most trials")->capture_default_str();
  adapt_cmd->add_option("--out", adapt_args.out, "Log the adaptation to this new HDF5 file");
  adapt_cmd->add_option("--island", adapt_args.island, "The map's island")->capture_default_str();
  adapt_cmd->add_option("--generation", adapt_args.generation,
                        "The map after this generation (default: the last)");
  adapt_cmd->add_option("--seed", adapt_args.seed, "Keys the draws of random and ga")
      ->capture_default_str();
  adapt_cmd->add_option("--ga-population", adapt_args.ga_population, "The GA baseline's population")
      ->capture_default_str();
  adapt_cmd
      ->add_option("--length", adapt_args.settings.gp.length,
                   "The kernel's length scale in the unit box of the descriptors")
      ->capture_default_str();
  adapt_cmd->add_option("--variance", adapt_args.settings.gp.variance, "The kernel's variance")
      ->capture_default_str();
  adapt_cmd->add_option("--noise", adapt_args.settings.gp.noise, "The variance of a trial's noise")
      ->capture_default_str();
  adapt_cmd
      ->add_option("--kappa", adapt_args.settings.kappa,
                   "The weight of the sd in the upper confidence bound")
      ->capture_default_str();
  adapt_cmd
      ->add_option("--alpha", adapt_args.settings.alpha,
                   "Stop once the best trial reaches alpha x the best prediction")
      ->capture_default_str();
  adapt_cmd->add_option("--replay", adapt_args.replay,
                        "Run a logged adaptation again and check it bit for bit");
  adapt_cmd->add_flag("--json", adapt_args.json, "Print the result as one JSON object");
  adapt_cmd->add_option("--trajectory", adapt_args.trajectory,
                        "Record a trial's episode (its first scenario) for replay and animation");
  adapt_cmd->add_option("--trajectory-trial", adapt_args.trajectory_trial,
                        "The trial --trajectory records, from 0 (default: the best)");
  adapt_cmd->add_option("--trajectory-every", adapt_args.trajectory_every,
                        "Record every n-th step (default 1)");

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
    if (*adapt_cmd) {
      for (int i = 0; i < argc; ++i) adapt_args.command_line += cat(i > 0 ? " " : "", argv[i]);
      for (const char* name : {"--damage", "--set", "--method", "--trials", "--out", "--island",
                               "--generation", "--seed", "--ga-population", "--length",
                               "--variance", "--noise", "--kappa", "--alpha"}) {
        if (adapt_cmd->get_option(name)->count() > 0) adapt_args.fresh_options.push_back(name);
      }
      return run_adapt(adapt_args);
    }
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
