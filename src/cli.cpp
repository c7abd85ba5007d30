#include "cli.hpp"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>

#include "bench.hpp"
#include "error.hpp"
#include "job.hpp"
#include "text.hpp"
#include "trajectory.hpp"

namespace evowalk {
namespace {

struct EvaluateArgs {
  std::string genome;
  std::string job;
  bool json = false;
  std::string trajectory;
  std::int64_t every = 1;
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
    const Gene& gene = s.genes.genes[static_cast<std::size_t>(k)];
    const PermutationBlock* block = s.genes.block_of(k);
    g.push_back(block != nullptr ? k - block->first : (gene.lower + gene.upper) / 2);
  }
  return g;
}

void print_result(const EvalResult& r) {
  std::printf("fitness            %.6f%s\n", r.fitness, r.valid ? "" : "  (invalid: blow-up)");
  std::printf("termination        %s\n", termination_name(r.termination));
  std::printf("distance           %.4f m\n", r.distance);
  std::printf("speed              %.4f m/s\n", r.speed);
  std::printf("sim_time           %.4f s (%lld steps)\n", r.sim_time,
              static_cast<long long>(r.steps));
  std::printf("leg_activity       %.3f %.3f %.3f %.3f rad/s (%s, %s, %s, %s)\n", r.leg_activity[0],
              r.leg_activity[1], r.leg_activity[2], r.leg_activity[3], kLegNames[0], kLegNames[1],
              kLegNames[2], kLegNames[3]);
  std::printf("height             mean %.4f m, min %.4f m\n", r.mean_height, r.min_height);
  std::printf("tilt               mean %.2f deg, max %.2f deg\n", r.mean_tilt, r.max_tilt);
  std::printf("energy             %.2f J\n", r.energy);
  std::printf("cost_of_transport  %.4f\n", r.cost_of_transport);
  std::printf("max_limit_excess   %.3f deg\n", r.max_limit_excess);
}

int run_evaluate(const EvaluateArgs& args) {
  const Job job = job_or_defaults(args.job);
  const Genome genome = parse_genome(args.genome, job.eval.genes, "--genome");
  if (!args.trajectory.empty()) {
    const auto dir = std::filesystem::absolute(args.trajectory).parent_path();
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(cat("--trajectory: directory '", dir.string(), "' does not exist"));
    }
  }
  if (args.trajectory.empty()) {
    const EvalResult r = evaluate(job.eval, genome);
    if (args.json) {
      std::printf("%s\n", to_json(r).c_str());
    } else {
      print_result(r);
    }
    return 0;
  }
  TrajectoryRecorder recorder(args.every);
  const EvalResult r = evaluate(job.eval, genome, &recorder);
  recorder.write(args.trajectory, job.eval, job.text, genome, r);
  if (args.json) {
    std::printf("%s\n", to_json(r).c_str());
  } else {
    print_result(r);
    std::printf("trajectory         %s (%lld frames)\n", args.trajectory.c_str(),
                static_cast<long long>(recorder.frames()));
  }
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
  evaluate_cmd
      ->add_option("--genome", eval_args.genome,
                   "Comma-separated gene values, in the controller's gene order")
      ->required();
  evaluate_cmd->add_option("--job", eval_args.job, "Job file (TOML); defaults if omitted");
  evaluate_cmd->add_flag("--json", eval_args.json, "Print the result as one JSON object");
  evaluate_cmd->add_option("--trajectory", eval_args.trajectory,
                           "Write the pose of every body to this HDF5 file");
  evaluate_cmd
      ->add_option("--trajectory-every", eval_args.every, "Record every n-th step (default 1)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));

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
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  try {
    if (*evaluate_cmd) return run_evaluate(eval_args);
    if (*bench_cmd) return run_bench_command(bench_args);
  } catch (const InputError& e) {
    std::fprintf(stderr, "evowalk: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evowalk: failed: %s\n", e.what());
    return 1;
  }
  return 2;
}

}  // namespace evowalk
