#include "evaluate.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "bits.hpp"
#include "error.hpp"
#include "job.hpp"
#include "json.hpp"
#include "metrics.hpp"
#include "problem.hpp"
#include "regenerate.hpp"
#include "runlog.hpp"
#include "text.hpp"
#include "trajectory.hpp"

namespace evowalk {
namespace {

Job job_or_defaults(const std::string& path, const std::vector<std::string>& overrides = {}) {
  if (!path.empty()) return load_job(path, overrides);
  if (!overrides.empty()) return parse_job("", "(defaults)", overrides);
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
  // A log under log.genomes = "keys" leaves out what the island's algorithm makes again.
  const Location& w = out.where;
  out.genome =
      read_genome_kept(args.from, w.generation, w.island, w.index) == GenomeKept::kRegenerable
          ? regenerate_genome(out.job, args.from, w.generation, w.island, w.index)
          : read_genome(args.from, w.generation, w.island, w.index);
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

}  // namespace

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
  const Problem& problem = problem_of(job.eval.task);
  if (!args.trajectory.empty() && !problem.has_physics()) {
    throw InputError(cat("--trajectory: the job's task is ", problem.describe(job.eval.task),
                         ", which has no physics to record"));
  }
  if (!args.trajectory.empty()) {
    const auto dir = std::filesystem::absolute(args.trajectory).parent_path();
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(cat("--trajectory: directory '", dir.string(), "' does not exist"));
    }
  }
  if ((args.scenarios > 0) != (args.scenario_seed > 0)) {
    throw InputError("evaluate: --scenarios and --scenario-seed go together");
  }
  // Held-out scenarios replace the job's set; the log's fitness is then no yardstick.
  const bool held_out = args.scenarios > 0;
  if (held_out) {
    const std::uint64_t trained = job.eval.scenarios.seed != 0
                                      ? job.eval.scenarios.seed
                                      : (logged ? from_log_seed : job.run.seed);
    if (args.scenario_seed == trained) {
      throw InputError(cat("--scenario-seed: ", args.scenario_seed,
                           " keys the job's own scenarios; held-out scenarios need another seed"));
    }
    job.eval.scenarios.count = args.scenarios;
    job.eval.scenarios.seed = args.scenario_seed;
    job.eval.scenarios.mode = ScenarioMode::kFixed;
    logged_scenarios.clear();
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
  std::vector<EvalResult> results(chosen.size());
  // Each scenario in a fresh world of its own: in parallel, the same bits as one by one.
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t j = 0; j < chosen.size(); ++j) {
    const int k = chosen[j];
    const bool observe = record && k == recorded;
    results[j] = evaluate(job.eval, genome, scenarios[k], observe ? &recorder : nullptr);
  }
  // Every scenario evaluated: their aggregate is the individual's result; one: its own.
  const EvalResult r =
      args.scenario < 0 ? aggregate_results(job.eval.scenarios, results) : results.front();
  if (record) {
    recorder.write(args.trajectory, job.eval, resolved_toml(job), genome, scenarios[recorded],
                   to_json(results.front()));
  }
  if (held_out) logged.reset();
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
    if (held_out) json["held_out"] = {{"scenarios", count}, {"scenario_seed", args.scenario_seed}};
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
      std::printf(
          "%s\n",
          args.scenario < 0
              ? cat("aggregate          ", aggregate_name(job.eval.scenarios.aggregate), " over ",
                    count, held_out ? " held-out scenarios (seed " : "",
                    held_out ? cat(args.scenario_seed) : "", held_out ? "):" : " scenarios:")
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

int run_bench_command(const BenchArgs& args) {
  const Job job = job_or_defaults(args.job, args.set);
  const Genome genome = args.genome.empty() ? default_genome(job.eval)
                                            : parse_genome(args.genome, job.eval.genes, "--genome");
  const BenchReport report = run_bench(job.eval, genome, args.options);
  std::fputs(format_bench(report, args.json).c_str(), stdout);
  return 0;
}

std::string format_bench(const BenchReport& r, bool json) {
  if (json) return bench_json(r).dump() + "\n";
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "evowalk bench (%d steps per world; medians over the repeats)\n"
                "  raw Bullet stepping          %10.0f steps/s\n"
                "  evaluation (controller etc.) %10.0f steps/s\n"
                "  evaluation / raw             %10.3f  (median of the ratios of each repeat's "
                "pair, not the ratio of the two medians)\n"
                "  world construction           %10.1f us  (%.3f%% of a 5 s episode)\n"
                "  batch, 1 thread              %10.0f steps/s\n"
                "  batch, %d threads             %10.0f steps/s\n"
                "  parallel efficiency          %10.3f  (median of the paired ratios, likewise)\n",
                r.steps, r.raw_steps_per_s, r.eval_steps_per_s, r.eval_over_raw, r.construction_us,
                100 * r.construction_share, r.batch_1_thread, r.threads, r.batch_n_threads,
                r.efficiency);
  std::string text = buf;
  if (r.scenario) {
    text += fmt::format(
        "  the job's scenario 0 / flat   {:10.3f}  (cost of a step on its {} ground with its "
        "perturbations, against the flat, unperturbed world above; median of paired ratios)\n",
        r.scenario_step_cost, r.terrain);
  }
  if (r.versus_sine) {
    text += fmt::format(
        "  {} step / sine step {:>{}.3f}  (cost of a step under the job's controller against "
        "the sine controller's, random genomes of each on flat ground; median of paired "
        "ratios)\n",
        r.controller, r.controller_step_cost, 24 - static_cast<int>(r.controller.size()));
  }
  return text;
}

}  // namespace evowalk
