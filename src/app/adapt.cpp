#include "adapt.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <span>
#include <utility>

#include "adapt_log.hpp"
#include "bits.hpp"
#include "error.hpp"
#include "job.hpp"
#include "json.hpp"
#include "metrics.hpp"
#include "problem.hpp"
#include "random.hpp"
#include "registry.hpp"
#include "runlog.hpp"
#include "text.hpp"
#include "trajectory.hpp"

namespace evowalk {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// `--damage KIND[,key=value...]` as overrides of the job's [damage] table.
std::vector<std::string> damage_overrides(const std::string& spec) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= spec.size()) {
    const std::size_t end = std::min(spec.find(',', start), spec.size());
    const std::string part = spec.substr(start, end - start);
    if (part.empty()) throw InputError(cat("--damage: '", spec, "' has an empty part"));
    const bool assignment = part.find('=') != std::string::npos;
    if (start == 0 && assignment) {
      throw InputError(cat("--damage: '", spec, "' must start with the kind (",
                           fmt::format("{}", fmt::join(names_of(kDamageKindNames), ", ")), ")"));
    }
    if (start > 0 && !assignment) {
      throw InputError(cat("--damage: '", part,
                           "' is not key=value (a key of [damage]: leg, "
                           "joint, angle, fraction)"));
    }
    out.push_back(start == 0 ? cat("damage.kind=", part) : cat("damage.", part));
    start = end + 1;
  }
  return out;
}

std::vector<std::string> gene_names(const Job& job) {
  std::vector<std::string> names;
  for (const Gene& g : job.eval.genes.genes) names.push_back(g.name);
  return names;
}

// One trial: the genome on the damaged walker in the scenarios of the map run's generation 0 (a
// set of one, unless the job has more), their results aggregated as a run's individual's are.
class TrialRunner {
 public:
  TrialRunner(const Job& job, std::uint64_t map_seed)
      : job_(job), scenarios_(scenario_set(job.eval, map_seed, 0)) {}

  EvalResult operator()(const Genome& genome) const {
    std::vector<WorkItem> items;
    for (const Scenario& s : scenarios_) items.push_back({&genome, &s});
    const std::vector<EvalResult> results = evaluate_batch(job_.eval, items, omp_get_max_threads());
    return aggregate_results(job_.eval.scenarios, results);
  }

 private:
  const Job& job_;
  std::vector<Scenario> scenarios_;
};

Genome row_of(std::span<const double> values, std::size_t width, std::int64_t row) {
  const auto begin = values.begin() + static_cast<std::ptrdiff_t>(width) * row;
  return Genome(begin, begin + static_cast<std::ptrdiff_t>(width));
}

// The adaptation itself: a pure function of its inputs and the damaged walker's job.
class Adaptation {
 public:
  Adaptation(const AdaptInputs& in, const Job& job)
      : in_(in), job_(job), run_(job, in.map_seed), genes_(in.gene_names.size()) {}

  AdaptTrials run() {
    switch (in_.method) {
      case AdaptMethod::kTrialAndError:
        trial_and_error();
        break;
      case AdaptMethod::kMapBest:
        map_trial(best_row());
        out_.stop = AdaptStop::kTrials;
        break;
      case AdaptMethod::kRandom:
        random_trials();
        break;
      case AdaptMethod::kGa:
        ga_trials();
        break;
    }
    return std::move(out_);
  }

 private:
  // The map's best elite: the highest fitness, the first row of equals.
  std::int64_t best_row() const {
    return std::max_element(in_.fitness.begin(), in_.fitness.end()) - in_.fitness.begin();
  }

  void record(std::int64_t row, const Genome& genome, const EvalResult& result) {
    out_.map_row.push_back(row);
    out_.genomes.insert(out_.genomes.end(), genome.begin(), genome.end());
    out_.results.push_back(result);
    out_.predicted_mean.push_back(kNaN);
    out_.predicted_sd.push_back(kNaN);
    out_.best_prediction.push_back(kNaN);
  }

  EvalResult map_trial(std::int64_t row) {
    const Genome genome = row_of(in_.genomes, genes_, row);
    const EvalResult result = run_(genome);
    record(row, genome, result);
    return result;
  }

  void trial_and_error() {
    BehaviourMap map{static_cast<int>(in_.descriptors.size()), {}, in_.fitness};
    for (std::size_t c = 0; c < in_.fitness.size(); ++c) {
      for (std::size_t j = 0; j < in_.descriptors.size(); ++j) {
        const double v = in_.descriptor_values[c * in_.descriptors.size() + j];
        map.points.push_back((v - in_.lower[j]) / (in_.upper[j] - in_.lower[j]));
      }
    }
    TrialAndError search(map, in_.settings);
    out_.stop = AdaptStop::kTrials;
    for (int t = 0; t < in_.trials; ++t) {
      const int cell = search.next();
      if (cell < 0) {
        out_.stop = AdaptStop::kExhausted;
        break;
      }
      const double mean = search.means()[cell], sd = search.sds()[cell];
      const EvalResult result = map_trial(cell);
      search.tell(cell, result.fitness);
      out_.predicted_mean.back() = mean;
      out_.predicted_sd.back() = sd;
      out_.best_prediction.back() = search.best_prediction();
      out_.model_mean.insert(out_.model_mean.end(), search.means().begin(), search.means().end());
      out_.model_sd.insert(out_.model_sd.end(), search.sds().begin(), search.sds().end());
      if (search.done()) {
        out_.stop = AdaptStop::kReached;
        break;
      }
    }
    if (out_.stop == AdaptStop::kTrials && search.next() < 0) out_.stop = AdaptStop::kExhausted;
  }

  // Distinct rows of the map in the order a partial Fisher-Yates shuffle keyed by the seed
  // draws them.
  void random_trials() {
    std::vector<std::int64_t> rows(in_.fitness.size());
    std::iota(rows.begin(), rows.end(), 0);
    RandomStream stream(in_.seed, 0, 0, 0, Purpose::kAdapt);
    const auto n = std::ssize(rows);
    out_.stop = in_.trials >= n ? AdaptStop::kExhausted : AdaptStop::kTrials;
    for (std::ptrdiff_t t = 0; t < std::min<std::ptrdiff_t>(in_.trials, n); ++t) {
      std::swap(rows[t], rows[t + stream.below(n - t)]);
      map_trial(rows[t]);
    }
  }

  // The job's GA from generation 0 on the damaged walker with ga_population walkers and one
  // elite, every evaluation a trial (an elite keeps its result), until the trials are spent.
  void ga_trials() {
    const Problem& problem = problem_of(job_.eval.task);
    IslandSettings island = job_.island;
    island.population = in_.ga_population;
    island.elitism = 1;
    island.reevaluate_elites = false;
    const AlgorithmContext context{job_.eval.genes, problem.measures(), island, in_.seed, 0};
    const std::unique_ptr<Algorithm> ga =
        make_algorithm(algorithm_kind<GaPlugin>(), context, job_.configs);
    Population population = ga->initial();
    out_.stop = AdaptStop::kTrials;
    for (std::int64_t g = 0;; ++g) {
      std::vector<Evaluation> evaluations(static_cast<std::size_t>(population.size()));
      for (int p = 0; p < population.size(); ++p) {
        if (g > 0 && population.origin[p] == Origin::kElite) continue;
        if (out_.trials() == in_.trials) return;
        const Genome genome = population.genome(p);
        const EvalResult result = run_(genome);
        record(-1, genome, result);
        population.fitness[p] = result.fitness;
        evaluations[p] = {result.valid, problem.measure_values(result)};
      }
      ga->tell(population, evaluations, g);
      population = ga->next(population, g + 1);
    }
  }

  const AdaptInputs& in_;
  const Job& job_;
  TrialRunner run_;
  std::size_t genes_;
  AdaptTrials out_;
};

// The map's archive after the chosen generation, and what adaptation needs of the map run.
AdaptInputs read_map(const AdaptArgs& args, const RunInfo& info, const Job& map_job) {
  AdaptInputs in;
  in.map_path = args.map;
  in.map_job_text = info.job_text;
  in.map_seed = info.seed;
  in.map_island = args.island;
  if (info.generations == 0) {
    throw InputError(cat(args.map, ": the map has no complete generation yet"));
  }
  in.map_generation = args.generation >= 0 ? args.generation : info.generations - 1;
  const LoggedArchive archive = read_archive(args.map, args.island, in.map_generation);
  const MapElitesConfig& config = map_job.config<MapElitesPlugin>();
  in.descriptors = config.descriptors;
  in.lower = config.lower;
  in.upper = config.upper;
  in.gene_names = info.gene_names;
  const std::size_t d = in.descriptors.size(), k = in.gene_names.size();
  if (static_cast<std::size_t>(archive.cell_size) != 3 + d + k) {
    throw InputError(cat(args.map, ": island ", args.island, "'s archive has cells of ",
                         archive.cell_size, " values, not a MAP-Elites archive over ", d,
                         " descriptors of genomes of ", k, " genes (", 3 + d + k, ")"));
  }
  for (std::int64_t c = 0; c < archive.cells; ++c) {
    const std::span<const double> cell(archive.values.data() + c * archive.cell_size,
                                       static_cast<std::size_t>(archive.cell_size));
    if (std::isnan(cell[0])) continue;
    in.cells.push_back(c);
    in.fitness.push_back(cell[0]);
    in.descriptor_values.insert(in.descriptor_values.end(), cell.begin() + 3,
                                cell.begin() + 3 + static_cast<std::ptrdiff_t>(d));
    in.genomes.insert(in.genomes.end(), cell.begin() + 3 + static_cast<std::ptrdiff_t>(d),
                      cell.end());
  }
  if (in.cells.empty()) {
    throw InputError(cat(args.map, ": island ", args.island, "'s archive after generation ",
                         in.map_generation, " has no elite"));
  }
  return in;
}

// A fresh adaptation's inputs and damaged job, from the map and the command line.
std::pair<AdaptInputs, Job> prepare(const AdaptArgs& args) {
  AdaptInputs settings;
  settings.settings = args.settings;
  settings.trials = args.trials;
  settings.seed = args.seed;
  settings.ga_population = args.ga_population;
  if (const std::string problem = adapt_settings_problem(settings); !problem.empty()) {
    throw InputError(problem);
  }
  const std::optional<AdaptMethod> method = parse_name(kAdaptMethodNames, args.method);
  if (!method) {
    throw InputError(cat("--method: '", args.method, "' is not one of ",
                         fmt::format("{}", fmt::join(names_of(kAdaptMethodNames), ", "))));
  }
  if (args.generation < -1) {
    throw InputError(cat("--generation: ", args.generation, " is not a generation"));
  }
  const RunInfo info = read_run_info(args.map);
  if (args.island < 0 || args.island >= info.islands) {
    throw InputError(cat("--island: ", args.island, " is out of range: the map has islands 0 to ",
                         info.islands - 1));
  }
  const Job map_job = parse_job(info.job_text, args.map + " (job)");
  AdaptInputs in = read_map(args, info, map_job);
  std::vector<std::string> overrides = damage_overrides(args.damage);
  overrides.insert(overrides.end(), args.set.begin(), args.set.end());
  Job job = parse_job(info.job_text, args.map + " (job)", overrides);
  if (const std::vector<std::string> names = gene_names(job); names != in.gene_names) {
    throw InputError(cat("--set: the damaged walker's genes differ from the map's (", names.size(),
                         " against ", in.gene_names.size(), "): its controller must be the map's"));
  }
  in.job_text = resolved_toml(job);
  in.method = *method;
  in.settings = settings.settings;
  in.trials = settings.trials;
  in.seed = settings.seed;
  in.ga_population = settings.ga_population;
  return {std::move(in), std::move(job)};
}

std::string damage_text(const DamageConfig& d) {
  if (d.kind == DamageKind::kNone) return "none";
  std::string text =
      cat(name_of(kDamageKindNames, d.kind), " of the ", name_of(kDamagedLegNames, d.leg), " leg");
  if (d.strikes_joint()) text += cat(", ", name_of(kDamagedJointNames, d.joint));
  if (d.kind == DamageKind::kLocked) text += fmt::format(" at {:g} deg", d.angle);
  if (d.kind == DamageKind::kWeak || d.kind == DamageKind::kShort) {
    text += fmt::format(", fraction {:g}", d.fraction);
  }
  return text;
}

// The trial of highest fitness (the first of equals).
int best_trial(const AdaptTrials& t) {
  int best = 0;
  for (int j = 1; j < t.trials(); ++j) {
    if (t.results[j].fitness > t.results[best].fitness) best = j;
  }
  return best;
}

void print(const AdaptInputs& in, const AdaptTrials& t, const Job& job, bool json) {
  const int best = best_trial(t);
  if (json) {
    nlohmann::ordered_json out = {{"method", name_of(kAdaptMethodNames, in.method)},
                                  {"map", in.map_path},
                                  {"elites", in.cells.size()},
                                  {"damage", damage_text(job.eval.damage)},
                                  {"stop", name_of(kAdaptStopNames, t.stop)},
                                  {"best_trial", best},
                                  {"best_fitness", json_number(t.results[best].fitness)},
                                  {"trials", nlohmann::ordered_json::array()}};
    for (int j = 0; j < t.trials(); ++j) {
      const std::int64_t row = t.map_row[j];
      nlohmann::ordered_json trial = {
          {"trial", j},
          {"cell", row < 0 ? -1 : in.cells[static_cast<std::size_t>(row)]},
          {"map_fitness", json_number(row < 0 ? kNaN : in.fitness[static_cast<std::size_t>(row)])},
          {"predicted_mean", json_number(t.predicted_mean[j])},
          {"predicted_sd", json_number(t.predicted_sd[j])},
          {"result", result_json(t.results[j])}};
      out["trials"].push_back(std::move(trial));
    }
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  std::printf("adaptation         %s, %d trials at most, on the map %s (%zu elites)\n",
              name_of(kAdaptMethodNames, in.method), in.trials, in.map_path.c_str(),
              in.cells.size());
  std::printf("damage             %s\n", damage_text(job.eval.damage).c_str());
  std::printf("%5s %8s %10s %16s %10s %10s\n", "trial", "cell", "map", "predicted", "fitness",
              "speed m/s");
  for (int j = 0; j < t.trials(); ++j) {
    const std::int64_t row = t.map_row[j];
    const std::string predicted =
        std::isnan(t.predicted_mean[j])
            ? std::string("-")
            : fmt::format("{:.3f} +- {:.3f}", t.predicted_mean[j], t.predicted_sd[j]);
    std::printf(
        "%5d %8s %10s %16s %10.4f %10.4f\n", j,
        row < 0 ? "-" : cat(in.cells[static_cast<std::size_t>(row)]).c_str(),
        row < 0 ? "-" : fmt::format("{:.4f}", in.fitness[static_cast<std::size_t>(row)]).c_str(),
        predicted.c_str(), t.results[j].fitness, t.results[j].speed);
  }
  std::printf("best               trial %d: fitness %.6f\n", best, t.results[best].fitness);
  const char* why = t.stop == AdaptStop::kReached
                        ? "the best trial reached alpha x the best prediction"
                    : t.stop == AdaptStop::kExhausted ? "every elite of the map was tried"
                                                      : "the trials were spent";
  std::printf("stopped            %s\n", why);
}

// What of a replay differs from its log: "" if nothing.
std::string difference(const AdaptTrials& logged, const AdaptTrials& again) {
  if (logged.trials() != again.trials()) {
    return cat(logged.trials(), " trials logged, ", again.trials(), " made again");
  }
  for (int j = 0; j < logged.trials(); ++j) {
    const EvalResult &x = logged.results[j], &y = again.results[j];
    const double a = x.fitness, b = y.fitness;
    if (logged.map_row[j] != again.map_row[j] || !same_bits(a, b)) {
      return cat("trial ", j, ": logged map row ", logged.map_row[j], " fitness ",
                 fmt::format("{:.17g}", a), ", made again ", again.map_row[j], " ",
                 fmt::format("{:.17g}", b));
    }
    if (x.valid != y.valid || x.termination != y.termination) {
      return cat("trial ", j, ": its verdict (valid, termination) differs");
    }
    for (const Metric& m : kMetrics) {
      const bool same = m.count != nullptr  ? x.*m.count == y.*m.count
                        : m.real != nullptr ? same_bits(x.*m.real, y.*m.real)
                                            : same_bits(x.*m.legs, y.*m.legs);
      if (!same) return cat("trial ", j, ": trial/", m.name, " differs");
    }
  }
  const std::array<
      std::pair<const char*, std::pair<const std::vector<double>*, const std::vector<double>*>>, 6>
      columns = {{{"trial/genome", {&logged.genomes, &again.genomes}},
                  {"trial/predicted_mean", {&logged.predicted_mean, &again.predicted_mean}},
                  {"trial/predicted_sd", {&logged.predicted_sd, &again.predicted_sd}},
                  {"trial/best_prediction", {&logged.best_prediction, &again.best_prediction}},
                  {"model/mean", {&logged.model_mean, &again.model_mean}},
                  {"model/sd", {&logged.model_sd, &again.model_sd}}}};
  for (const auto& [name, pair] : columns) {
    if (!same_bits(*pair.first, *pair.second)) return cat(name, " differs");
  }
  if (logged.stop != again.stop) return "the stop differs";
  return "";
}

}  // namespace

int print_adapt_info(const std::string& path, bool json) {
  const AdaptLog log = read_adapt_log(path);
  const AdaptInputs& in = log.inputs;
  const AdaptTrials& t = log.trials;
  const Job job = parse_job(in.job_text, path + " (job)");
  const int best = best_trial(t);
  const double intact = *std::max_element(in.fitness.begin(), in.fitness.end());
  if (json) {
    const nlohmann::ordered_json out = {{"adaptation", path},
                                        {"method", name_of(kAdaptMethodNames, in.method)},
                                        {"max_trials", in.trials},
                                        {"stop", name_of(kAdaptStopNames, t.stop)},
                                        {"map", in.map_path},
                                        {"map_island", in.map_island},
                                        {"map_generation", in.map_generation},
                                        {"elites", in.cells.size()},
                                        {"map_best_fitness", json_number(intact)},
                                        {"damage", damage_text(job.eval.damage)},
                                        {"trials", t.trials()},
                                        {"best_trial", best},
                                        {"best_fitness", json_number(t.results[best].fitness)},
                                        {"wall_seconds", json_number(t.wall_seconds)}};
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("adaptation:   %s\n", path.c_str());
  std::printf("method:       %s, %d trials at most; stopped: %s\n",
              name_of(kAdaptMethodNames, in.method), in.trials, name_of(kAdaptStopNames, t.stop));
  std::printf("map:          %s, island %d after generation %lld (%zu elites, the best %.6g)\n",
              in.map_path.c_str(), in.map_island, static_cast<long long>(in.map_generation),
              in.cells.size(), intact);
  std::printf("damage:       %s\n", damage_text(job.eval.damage).c_str());
  std::printf("trials:       %d in %.1f s; the best, trial %d: fitness %.6g\n", t.trials(),
              t.wall_seconds, best, t.results[best].fitness);
  return 0;
}

int run_adapt(const AdaptArgs& args) {
  if (args.map.empty() == args.replay.empty()) {
    throw InputError("adapt: give exactly one of MAP and --replay");
  }
  if (!args.replay.empty() && !args.fresh_options.empty()) {
    throw InputError(cat("adapt --replay: the adaptation comes from its log; ",
                         fmt::format("{}", fmt::join(args.fresh_options, ", ")),
                         " cannot be combined with it"));
  }
  if (args.trajectory_trial < -1) {
    throw InputError(cat("--trajectory-trial: ", args.trajectory_trial, " is not a trial"));
  }
  if (args.map.size() > 0 && args.damage.empty()) {
    throw InputError("adapt: --damage is required (KIND[,key=value...], or none)");
  }
  AdaptInputs in;
  Job job;
  std::optional<AdaptTrials> logged;
  if (!args.replay.empty()) {
    AdaptLog log = read_adapt_log(args.replay);
    in = std::move(log.inputs);
    logged = std::move(log.trials);
    job = parse_job(in.job_text, args.replay + " (job)");
    if (gene_names(job) != in.gene_names) {
      throw InputError(cat(args.replay, ": genome/name is not the genes of the log's job"));
    }
  } else {
    std::tie(in, job) = prepare(args);
  }
  if (args.trajectory_every < 1) {
    throw InputError(cat("--trajectory-every: ", args.trajectory_every, " must be 1 or more"));
  }
  if (!args.trajectory.empty()) {
    const auto dir = std::filesystem::absolute(args.trajectory).parent_path();
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(cat("--trajectory: directory '", dir.string(), "' does not exist"));
    }
  }
  if (!args.out.empty() && std::filesystem::exists(args.out)) {
    throw InputError(cat("--out: ", args.out,
                         " exists; an adaptation never overwrites a file (give another --out)"));
  }
  const auto start = std::chrono::steady_clock::now();
  AdaptTrials trials = Adaptation(in, job).run();
  trials.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  trials.command = args.replay.empty() ? args.command_line : logged->command;
  if (args.trajectory_trial >= trials.trials()) {
    throw InputError(cat("--trajectory-trial: ", args.trajectory_trial,
                         " is out of range: the adaptation made trials 0 to ",
                         trials.trials() - 1));
  }
  print(in, trials, job, args.json);
  int code = 0;
  if (logged) {
    const std::string diff = difference(*logged, trials);
    if (!args.json) {
      std::printf("replay             %s\n",
                  diff.empty() ? "reproduced bit for bit" : cat("NOT reproduced: ", diff).c_str());
    }
    if (!diff.empty()) code = 1;
  }
  if (!args.out.empty()) write_adapt_log(args.out, in, trials);
  if (!args.trajectory.empty()) {
    const int t = args.trajectory_trial >= 0 ? args.trajectory_trial : best_trial(trials);
    const Genome genome = row_of(trials.genomes, in.gene_names.size(), t);
    const Scenario scenario = scenario_set(job.eval, in.map_seed, 0).front();
    TrajectoryRecorder recorder(args.trajectory_every);
    const EvalResult r = evaluate(job.eval, genome, scenario, &recorder);
    recorder.write(args.trajectory, job.eval, in.job_text, genome, scenario, to_json(r));
    if (!args.json) {
      std::printf("trajectory         %s (trial %d, %lld frames)\n", args.trajectory.c_str(), t,
                  static_cast<long long>(recorder.frames()));
    }
  }
  return code;
}

}  // namespace evowalk
