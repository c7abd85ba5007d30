#include "bench.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace evowalk {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

// Settings whose episodes run exactly `steps` steps: no progress rule, an unreachable target.
EvalSettings fixed_length(EvalSettings s, int steps) {
  s.sim.max_time = steps * s.sim.timestep;
  s.sim.progress_window = 0;
  s.fitness.target_distance = 1e9;
  return s;
}

double raw_rate(const EvalSettings& s, int steps) {
  const auto start = std::chrono::steady_clock::now();
  WalkerWorld world(s.walker, s.sim.solver_settings(), DriveMode::kBulletMotor);
  for (int i = 0; i < steps; ++i) {
    for (int j = 0; j < kJoints; ++j) world.set_bullet_motor_target(j, 0.0, s.sim.timestep);
    world.step(s.sim.timestep);
  }
  return steps / seconds_since(start);
}

double eval_rate(const EvalSettings& s, const Genome& genome, const Scenario& scenario) {
  const auto start = std::chrono::steady_clock::now();
  const EvalResult r = evaluate(s, genome, scenario);
  return static_cast<double>(r.steps) / seconds_since(start);
}

// The settings on the plane, unperturbed, with one scenario.
EvalSettings on_flat_ground(EvalSettings s) {
  s.terrain = TerrainConfig{};
  s.perturbation = PerturbationConfig{};
  s.scenarios = ScenarioConfig{};
  return s;
}

double batch_rate(const EvalSettings& s, const std::vector<Genome>& genomes, int threads) {
  const auto start = std::chrono::steady_clock::now();
  const auto results = evaluate_batch(s, genomes, threads);
  double steps = 0;
  for (const auto& r : results) steps += static_cast<double>(r.steps);
  return steps / seconds_since(start);
}

// Steps per second evaluating `genomes` one after another on flat ground.
double genomes_rate(const EvalSettings& s, const std::vector<Genome>& genomes) {
  const Scenario flat = scenario_of(s, 0, 0, 0);
  const auto start = std::chrono::steady_clock::now();
  double steps = 0;
  for (const Genome& g : genomes) steps += static_cast<double>(evaluate(s, g, flat).steps);
  return steps / seconds_since(start);
}

// `count` random genomes of the genes of `s`.
std::vector<Genome> random_genomes(const EvalSettings& s, int count) {
  std::vector<Genome> genomes;
  for (int k = 0; k < count; ++k) {
    RandomStream stream(0, 0, 0, k, Purpose::kTest);
    genomes.push_back(random_genome(s.genes, stream));
  }
  return genomes;
}

// The cost of a step under the controller of `s` over one under the sine controller with the
// same drives, both on flat ground over `steps` steps split among a few random genomes.
double controller_step_cost(const EvalSettings& s, const BenchOptions& options) {
  constexpr int kGenomes = 4;
  const EvalSettings own = fixed_length(on_flat_ground(s), std::max(1, options.steps / kGenomes));
  EvalSettings sine = own;
  sine.controller = ControllerConfig{};
  sine.controller.kind = ControllerKind::kSine;
  sine.controller.sine_spring = s.controller.sine_spring;
  sine.controller.sine_damper = s.controller.sine_damper;
  sine.genes = gene_spec(sine.controller, sine.walker);
  const std::vector<Genome> own_genomes = random_genomes(own, kGenomes);
  const std::vector<Genome> sine_genomes = random_genomes(sine, kGenomes);
  genomes_rate(own, own_genomes);  // warm-up
  std::vector<double> cost;
  for (int r = 0; r < options.repeats; ++r) {
    const double sine_rate = genomes_rate(sine, sine_genomes);
    cost.push_back(sine_rate / genomes_rate(own, own_genomes));
  }
  return median(cost);
}

}  // namespace

BenchReport run_bench(const EvalSettings& settings, const Genome& genome,
                      const BenchOptions& options) {
  BenchReport report;
  report.steps = options.steps;
  report.threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const EvalSettings single = fixed_length(on_flat_ground(settings), options.steps);
  const Scenario flat = scenario_of(single, 0, 0, 0);
  // The job's own first scenario (its terrain built once, as a run builds it once per set).
  const EvalSettings job = fixed_length(settings, options.steps);
  const Scenario own = scenario_of(job, 0, 0, 0);
  report.scenario = !settings.terrain.plain() || !settings.perturbation.none();
  report.terrain = terrain_kind_name(settings.terrain.kind);

  // Raw and evaluated stepping alternate, so drifting machine load hits both alike.
  std::vector<double> raw, eval, ratio, build, cost;
  eval_rate(single, genome, flat);  // warm-up
  for (int r = 0; r < options.repeats; ++r) {
    raw.push_back(raw_rate(single, options.steps));
    eval.push_back(eval_rate(single, genome, flat));
    ratio.push_back(eval.back() / raw.back());
    if (report.scenario) cost.push_back(eval.back() / eval_rate(job, genome, own));
    constexpr int kWorlds = 200;
    const auto start = std::chrono::steady_clock::now();
    for (int w = 0; w < kWorlds; ++w) {
      WalkerWorld world(settings.walker, settings.sim.solver_settings());
    }
    build.push_back(seconds_since(start) / kWorlds * 1e6);
  }
  report.raw_steps_per_s = median(raw);
  report.eval_steps_per_s = median(eval);
  report.eval_over_raw = median(ratio);
  report.construction_us = median(build);
  if (report.scenario) report.scenario_step_cost = median(cost);
  const double episode_us = 5.0 / settings.sim.timestep / report.eval_steps_per_s * 1e6;
  report.construction_share = report.construction_us / episode_us;

  if (!settings.task.function && settings.controller.kind != ControllerKind::kSine) {
    report.versus_sine = true;
    report.controller = controller_kind_name(settings.controller.kind);
    report.controller_step_cost = controller_step_cost(settings, options);
  }

  const EvalSettings batch = fixed_length(on_flat_ground(settings), options.batch_steps);
  const std::vector<Genome> genomes = random_genomes(batch, options.batch);
  // Efficiency is the median of paired ratios: each pair runs back to back under the same load.
  std::vector<double> one, many, efficiency;
  for (int r = 0; r < options.repeats; ++r) {
    one.push_back(batch_rate(batch, genomes, 1));
    many.push_back(batch_rate(batch, genomes, report.threads));
    efficiency.push_back(many.back() / (report.threads * one.back()));
  }
  report.batch_1_thread = median(one);
  report.batch_n_threads = median(many);
  report.efficiency = median(efficiency);
  return report;
}

}  // namespace evowalk
