#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "controllers.hpp"
#include "functions.hpp"
#include "genome.hpp"
#include "names.hpp"
#include "scenario.hpp"
#include "walker.hpp"

namespace evowalk {

// The `[sim]` table; the solver's keys are SolverSettings' (walker.hpp).
struct SimConfig {
  double timestep = 1.0 / 240.0;  // s, one fixed Bullet step
  int solver_iterations = SolverSettings{}.iterations;
  double max_time = 180.0;       // s of simulated time
  double progress_window = 5.0;  // s; 0 disables the progress rule
  double progress_min = 0.2;     // m along +x the walker must advance in every window
  double blowup_speed = 100.0;   // m/s; any body faster than this has exploded
  SolverKind solver = SolverSettings{}.kind;
  double sor = SolverSettings{}.sor;
  double warm_starting = SolverSettings{}.warm_starting;
  RowOrder row_order = SolverSettings{}.row_order;

  SolverSettings solver_settings() const {
    return {solver, solver_iterations, sor, warm_starting, row_order};
  }
};

enum class FitnessKind : std::int8_t {
  kSeed = 0,             // the thesis' capped formula (below); reaching the target ends the episode
  kDistance = 1,         // m along +x in the episode's time
  kSpeed = 2,            // body lengths per second, uncapped
  kCostOfTransport = 3,  // a minimum speed first, then as little energy per metre as possible
  kWeighted = 4,         // a weighted sum of distance, speed and cost of transport
};
inline constexpr std::array<Named<FitnessKind>, 5> kFitnessKindNames = {{
    {FitnessKind::kSeed, "seed"},
    {FitnessKind::kDistance, "distance"},
    {FitnessKind::kSpeed, "speed"},
    {FitnessKind::kCostOfTransport, "cost_of_transport"},
    {FitnessKind::kWeighted, "weighted"},
}};
const char* fitness_kind_name(FitnessKind kind);
// The kind called `name` (as job files spell it), or nullopt.
std::optional<FitnessKind> parse_fitness_kind(std::string_view name);

// The `[fitness]` table. kind = seed is the seed's formula
// fitness = w_d min(d, target) / target + w_v min(v, cap) / cap, with d and v clamped at 0.
// kind = cost_of_transport scores v / min_speed below the minimum speed and
// 1 + 1 / (1 + cost_of_transport) at or above it. kind = weighted scores
// w_d d + w_v v / body length - cost_weight min(cost_of_transport, 100).
// The gait gate (gate_stride > 0) asks every leg to swing: with g the smallest over the legs of
// clamp(2 stride / gate_stride - 1, 0, 1) (nothing for half the gate or less, all from the gate
// on), a positive fitness f becomes g f and a negative one f - (1 - g) |f|. A frozen leg only
// shakes as it is dragged (a stride of a few degrees), so a walker sliding on frozen legs scores
// nothing.
struct FitnessConfig {
  FitnessKind kind = FitnessKind::kSeed;
  double target_distance = 50.0;  // m; reaching it ends the episode (kind = seed only)
  double speed_cap = 0.3;         // m/s
  double distance_weight = 0.85;
  double speed_weight = 0.15;
  double min_speed = 0.3;    // m/s, for kind = cost_of_transport
  double cost_weight = 0.0;  // for kind = weighted
  double gate_stride = 0.0;  // deg of stride every leg needs for the full score; 0: no gate
};

// The `[task]` table: what an individual is evaluated on. kind = "walker" (the default) is the
// quadruped in its physics; a benchmark function's name (functions.hpp) makes the genome a point
// x of that function's box in `dimension` dimensions, scored without physics: fitness = -f(x),
// so the optimum scores 0 and run.fitness_threshold = -1e-8 ends a run at f <= 1e-8. Each is a
// Problem (problem.hpp), which problem_of picks.
struct TaskConfig {
  std::optional<FunctionKind> function;  // nullopt: the walker
  int dimension = 10;                    // of a function task
};

// The genes of a function task: x0 .. x{dimension-1}, each in the function's box
// (function_problem.cpp).
GeneSpec function_gene_spec(const TaskConfig& task);

// Everything one evaluation depends on: read-only, shared by all threads.
struct EvalSettings {
  TaskConfig task;
  WalkerSpec walker;
  SimConfig sim;
  FitnessConfig fitness;
  ControllerConfig controller;
  GeneSpec genes;  // resolved by the task's problem (problem.hpp) from the tables above
  TerrainConfig terrain;
  PerturbationConfig perturbation;
  ScenarioConfig scenarios;
  DamageConfig damage;
};

// Default settings (the seed controller, every table at its defaults).
EvalSettings default_settings();

enum class Termination : std::int8_t {
  kTargetReached = 0,
  kNoProgress = 1,
  kMaxTime = 2,
  kBlowUp = 3,
};
// In value order: the log lists them by value (population/termination's names).
inline constexpr std::array<Named<Termination>, 4> kTerminationNames = {{
    {Termination::kTargetReached, "target_reached"},
    {Termination::kNoProgress, "no_progress"},
    {Termination::kMaxTime, "max_time"},
    {Termination::kBlowUp, "blow_up"},
}};
static_assert(in_value_order(kTerminationNames));
const char* termination_name(Termination t);

// The outcome of one evaluation: its verdict (fitness, valid, termination) and every metric.
// Each metric is listed in kMetrics (metrics.hpp) too, which the log and every report (the app
// layer's) expand.
struct EvalResult {
  double fitness = 0;
  bool valid = true;  // false after a physics blow-up; fitness is then 0
  Termination termination = Termination::kMaxTime;
  double distance = 0;  // m along +x of the body's centre of mass
  double speed = 0;     // m/s, distance / sim_time
  double sim_time = 0;  // s
  std::int64_t steps = 0;
  std::array<double, kLegs> leg_activity{};  // mean |angular velocity| of a leg's joints, rad/s
  std::array<double, kLegs> duty_factor{};   // fraction of the steps a leg's foot is on the ground
  // deg between the 10th and 90th percentile of a leg\'s shoulder angle over the episode
  std::array<double, kLegs> stride{};
  double mean_height = 0;  // m, body centre of mass
  double min_height = 0;
  double mean_tilt = 0;  // deg between the body's up axis and the vertical
  double max_tilt = 0;
  double energy = 0;             // J, sum of |torque x joint velocity| dt over all joints
  double cost_of_transport = 0;  // energy / (m g distance); +inf without forward progress
  double max_limit_excess = 0;   // deg, worst excursion of any joint past its limits
  // A benchmark function's measures (kFunctions), its behaviour descriptors: no metric, and no
  // column of the log (a MAP-Elites archive keeps its elites' descriptors).
  std::array<double, kMaxFunctionMeasures> function_measures{};
};

// A read-only view of an episode after each step, for recorders and tests.
struct StepView {
  std::int64_t step;  // steps taken so far (0: the initial state)
  double time;
  const WalkerWorld& world;
  const Controller& controller;
  const std::array<double, kJoints>& angles;
  const std::array<double, kJoints>& torques;  // applied during the last step
  const std::array<JointDrive, kJoints>& drives;
  const std::array<double, 3>& push;  // impulse (N s) given to the body before the last step
  // Every sensor, as measured in this state, and as a controller sees it at the start of the
  // next step ([perturbation] noise and delay applied); the controller itself is given only the
  // sensors it reads.
  const Senses& measured;
  const Senses& seen;
};

class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void on_step(const StepView& view) = 0;
};

// Asked by a running episode every kInterruptSteps steps whether to end at once: for a stop that
// must not wait for a long episode. An episode so ended returns a result of no meaning, which its
// caller discards.
class Interrupt {
 public:
  virtual ~Interrupt() = default;
  // True once the episode is to end; cheap, and callable from any thread.
  virtual bool requested() = 0;
};
inline constexpr std::int64_t kInterruptSteps = 64;

// Scenario k of the set that generation `generation` of a run seeded `run_seed` evaluates in.
Scenario scenario_of(const EvalSettings& settings, std::uint64_t run_seed, int k,
                     std::int64_t generation);

// The scenario set of `generation`, in order.
std::vector<Scenario> scenario_set(const EvalSettings& settings, std::uint64_t run_seed,
                                   std::int64_t generation);

// Evaluates one genome (already validated) in `scenario` as the task's problem does (problem.hpp):
// the walker in a fresh world of the scenario; `interrupt`, if given, may end it early (see
// Interrupt).
EvalResult evaluate(const EvalSettings& settings, const Genome& genome, const Scenario& scenario,
                    StepObserver* observer = nullptr, Interrupt* interrupt = nullptr);

// Evaluates one genome in scenario 0 of a run seeded 0 (for plain jobs: flat ground, nothing
// perturbed, the scenario every run evaluates in).
EvalResult evaluate(const EvalSettings& settings, const Genome& genome,
                    StepObserver* observer = nullptr);

// One scenario's share of an individual's evaluation: what the evaluation works over.
struct WorkItem {
  const Genome* genome;
  const Scenario* scenario;
};

// How a batch can be given up part way (a stop signal), so that a long one ends within
// milliseconds: `requested` is asked by every thread between its episodes and every
// kInterruptSteps steps of them, so it must be cheap and thread-safe; `poll`, if set, only by the
// thread that called evaluate_batch, about every kPollSeconds while the batch runs (it may wait
// for news from other processes there). Once either returns true the batch is given up.
struct BatchStop {
  std::function<bool()> requested;
  std::function<bool()> poll;
  bool given_up = false;  // set by evaluate_batch: the results are incomplete, to be discarded
};
inline constexpr double kPollSeconds = 0.01;

// Evaluates every item with `threads` OpenMP threads (dynamic schedule); result k belongs to
// item k and does not depend on the thread count or scheduling. With `stop`, the batch may be
// given up (stop->given_up), its results then meaningless.
std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<WorkItem>& items, int threads,
                                       BatchStop* stop = nullptr);

// Evaluates many genomes in scenario 0 of a run seeded 0, as evaluate(settings, genome).
std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<Genome>& genomes, int threads);

// An individual's result over its scenarios (one result per scenario, in order): the fitness
// aggregated as the job says; valid only if every scenario is; the termination of the scenario
// of lowest fitness (the first of equals); each metric as kMetrics says (steps summed; max_tilt,
// max_limit_excess the largest and min_height the smallest; every other metric the mean). One
// scenario is its own aggregate.
EvalResult aggregate_results(const ScenarioConfig& scenarios, std::span<const EvalResult> results);

}  // namespace evowalk
