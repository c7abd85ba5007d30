#include "job.hpp"
#include "sweep_points.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include <array>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "controller.hpp"
#include "episode.hpp"
#include "error.hpp"
#include "test_support.hpp"
#include "text.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

// "table.key" of every `key = value` line of a TOML document written as resolved jobs are (one
// key per line, tables as [name] lines).
std::vector<std::string> keys_written(const std::string& text) {
  std::vector<std::string> keys;
  std::istringstream in(text);
  std::string line, table;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      table = line.substr(1, line.find(']') - 1);
    } else if (const std::size_t eq = line.find(" = "); eq != std::string::npos) {
      keys.push_back(table + "." + line.substr(0, eq));
    }
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

using testing::error_of;

std::string job_error(std::string_view text) {
  return error_of([&] { parse_job(text, "job.toml"); });
}

void expect_same_genes(const GeneSpec& a, const GeneSpec& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.genes.size(); ++k) {
    EXPECT_EQ(a.genes[k].name, b.genes[k].name);
    EXPECT_EQ(a.genes[k].unit, b.genes[k].unit) << a.genes[k].name;
    EXPECT_EQ(a.genes[k].lower, b.genes[k].lower) << a.genes[k].name;
    EXPECT_EQ(a.genes[k].upper, b.genes[k].upper) << a.genes[k].name;
  }
  ASSERT_EQ(a.blocks.size(), b.blocks.size());
  for (std::size_t i = 0; i < a.blocks.size(); ++i) {
    EXPECT_EQ(a.blocks[i].first, b.blocks[i].first);
    EXPECT_EQ(a.blocks[i].size, b.blocks[i].size);
    EXPECT_EQ(a.blocks[i].name, b.blocks[i].name);
  }
}

// A file in the test's temporary directory, removed at the end of the test.
class TempFile {
 public:
  TempFile(const std::string& name, std::string_view contents)
      : path_(std::filesystem::path(::testing::TempDir()) / name) {
    std::ofstream out(path_, std::ios::binary);
    out << contents;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

TEST(ParseJob, EmptyJobGivesAllDefaults) {
  const Job job = parse_job("", "job.toml");
  EXPECT_EQ(job.path, "job.toml");
  EXPECT_EQ(job.text, "");
  const SimConfig sim;
  EXPECT_EQ(job.eval.sim.timestep, sim.timestep);
  EXPECT_EQ(job.eval.sim.solver_iterations, sim.solver_iterations);
  EXPECT_EQ(job.eval.sim.max_time, sim.max_time);
  EXPECT_EQ(job.eval.sim.progress_window, sim.progress_window);
  EXPECT_EQ(job.eval.sim.blowup_speed, sim.blowup_speed);
  const FitnessConfig fitness;
  EXPECT_EQ(job.eval.fitness.target_distance, fitness.target_distance);
  EXPECT_EQ(job.eval.fitness.distance_weight, fitness.distance_weight);
  const WalkerSpec walker;
  EXPECT_EQ(job.eval.walker.body_size, walker.body_size);
  EXPECT_EQ(job.eval.walker.shoulder_limits, walker.shoulder_limits);
  EXPECT_EQ(job.eval.walker.torque_limit, walker.torque_limit);
  const ControllerConfig controller;
  EXPECT_EQ(job.eval.controller.kind, ControllerKind::kSeed);
  EXPECT_EQ(job.eval.controller.reach_tolerance, controller.reach_tolerance);
  EXPECT_TRUE(job.eval.controller.ranges.empty());
  expect_same_genes(job.eval.genes, default_settings().genes);
}

TEST(ParseJob, EmptyTablesAndCommentsGiveDefaults) {
  const Job job = parse_job(
      "# a job\n[sim]\n[walker]\n[fitness]\n[controller]\n[controller.ranges]\n", "job.toml");
  EXPECT_EQ(job.eval.sim.timestep, SimConfig{}.timestep);
  EXPECT_EQ(job.eval.walker.body_mass, WalkerSpec{}.body_mass);
  expect_same_genes(job.eval.genes, default_settings().genes);
}

TEST(ParseJob, ReadsValues) {
  constexpr std::string_view kText = R"(
[sim]
timestep = 0.002
solver_iterations = 20
progress_window = 0

[walker]
body_size = [1.2, 0.3, 0.6]
elbow_limits = [-100.0, 0.0]

[fitness]
speed_weight = 0.5

[controller]
kind = "sine"
sine_spring = 150.0
)";
  const Job job = parse_job(kText, "job.toml");
  EXPECT_EQ(job.text, kText);
  EXPECT_EQ(job.eval.sim.timestep, 0.002);
  EXPECT_EQ(job.eval.sim.solver_iterations, 20);
  EXPECT_EQ(job.eval.sim.progress_window, 0.0);
  EXPECT_EQ(job.eval.walker.body_size, (std::array<double, 3>{1.2, 0.3, 0.6}));
  EXPECT_EQ(job.eval.walker.elbow_limits, (std::array<double, 2>{-100.0, 0.0}));
  EXPECT_EQ(job.eval.fitness.speed_weight, 0.5);
  EXPECT_EQ(job.eval.fitness.distance_weight, FitnessConfig{}.distance_weight);
  EXPECT_EQ(job.eval.controller.kind, ControllerKind::kSine);
  EXPECT_EQ(job.eval.controller.sine_spring, 150.0);
  EXPECT_EQ(job.eval.controller.sine_damper, ControllerConfig{}.sine_damper);
  // The resolved genes are the sine controller's.
  EXPECT_EQ(job.eval.genes.size(), 3 * kJoints + 1);
  EXPECT_EQ(job.eval.genes.find("frequency"), 3 * kJoints);
  EXPECT_TRUE(job.eval.genes.blocks.empty());
}

TEST(ParseJob, AcceptsAnIntegerWhereAFloatIsExpected) {
  const Job job =
      parse_job("[sim]\nmax_time = 60\n[walker]\nbody_size = [1, 0.25, 1]\n", "job.toml");
  EXPECT_EQ(job.eval.sim.max_time, 60.0);
  EXPECT_EQ(job.eval.walker.body_size, (std::array<double, 3>{1.0, 0.25, 1.0}));
}

TEST(ParseJob, ControllerRangesChangeTheResolvedGenes) {
  const Job job = parse_job(
      "[controller]\n[controller.ranges]\nshoulder_spring = [100, 200]\nleg_time = [0.5, 0.5]\n",
      "job.toml");
  ASSERT_EQ(job.eval.controller.ranges.size(), 2u);
  EXPECT_EQ(job.eval.controller.ranges.at("shoulder_spring"), (std::array<double, 2>{100, 200}));
  const GeneSpec& genes = job.eval.genes;
  const Gene& spring = genes.genes[seed_gene::kShoulderSpring];
  EXPECT_EQ(spring.name, "shoulder_spring");
  EXPECT_EQ(spring.lower, 100.0);
  EXPECT_EQ(spring.upper, 200.0);
  EXPECT_EQ(genes.genes[seed_gene::kLegTime].lower, 0.5);
  EXPECT_EQ(genes.genes[seed_gene::kLegTime].upper, 0.5);
  // Every other gene keeps its default range.
  const GeneSpec defaults = default_settings().genes;
  for (int k = 0; k < genes.size(); ++k) {
    if (k == seed_gene::kShoulderSpring || k == seed_gene::kLegTime) continue;
    const auto uk = static_cast<std::size_t>(k);
    EXPECT_EQ(genes.genes[uk].lower, defaults.genes[uk].lower) << defaults.genes[uk].name;
    EXPECT_EQ(genes.genes[uk].upper, defaults.genes[uk].upper) << defaults.genes[uk].name;
  }
}

TEST(ParseJob, InlineRangesTableWorksToo) {
  const Job job = parse_job("[controller]\nranges = { elbow_spring = [20, 30] }\n", "job.toml");
  EXPECT_EQ(job.eval.genes.genes[seed_gene::kElbowSpring].lower, 20.0);
  EXPECT_EQ(job.eval.genes.genes[seed_gene::kElbowSpring].upper, 30.0);
}

TEST(ParseJob, NarrowerJointLimitsClampTheDefaultGeneRanges) {
  const Job job = parse_job("[walker]\nshoulder_limits = [-30, 30]\n", "job.toml");
  const Gene& front = job.eval.genes.genes[seed_gene::kShoulderFront];
  EXPECT_EQ(front.lower, -30.0);
  EXPECT_EQ(front.upper, -5.0);
  const Gene& back = job.eval.genes.genes[seed_gene::kShoulderBack];
  EXPECT_EQ(back.lower, 5.0);
  EXPECT_EQ(back.upper, 30.0);
  // The admissible bound of a range follows the joint limits too.
  const std::string msg = job_error(
      "[walker]\nshoulder_limits = [-30, 30]\n[controller.ranges]\n"
      "shoulder_front = [-40, -10]\n");
  EXPECT_CONTAINS(msg, "job.toml:4:");
  EXPECT_CONTAINS(msg, "controller.ranges.shoulder_front[0]: expected a number in [-30, 30]");
}

TEST(ParseJobErrors, UnknownKeyWithSuggestion) {
  const std::string msg = job_error("[sim]\ntimestpe = 0.01\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "sim.timestpe: unknown key; did you mean 'timestep'?");
}

// The example of docs/guide.md (Usage), to the column: an unknown key is reported where the key
// is, not where its value is.
TEST(ParseJobErrors, UnknownKeyIsReportedAtTheKeysColumn) {
  EXPECT_CONTAINS(job_error("[run]\nseed = 2\ntimestpe = 0.01\n"), "job.toml:3:1: run.timestpe");
  EXPECT_CONTAINS(job_error("[sim]\ntimestep = 0.01\n  timestpe = 0.01\n"),
                  "job.toml:3:3: sim.timestpe: unknown key; did you mean 'timestep'?");
}

TEST(ParseJobErrors, UnknownKeyFarFromAnyKnownKeyHasNoSuggestion) {
  const std::string msg = job_error("\n[walker]\nbody_size = [1, 1, 1]\ncolour = \"red\"\n");
  EXPECT_CONTAINS(msg, "job.toml:4:");
  EXPECT_CONTAINS(msg, "walker.colour: unknown key");
  EXPECT_EQ(msg.find("did you mean"), std::string::npos) << msg;
}

TEST(ParseJobErrors, UnknownTable) {
  const std::string typo = job_error("[sim]\ntimestep = 0.01\n[walkr]\nbody_mass = 3\n");
  EXPECT_CONTAINS(typo, "job.toml:3:");
  EXPECT_CONTAINS(typo, "walkr: unknown key; did you mean 'walker'?");
  const std::string other = job_error("[sweeps]\nrepeats = 4\n");
  EXPECT_CONTAINS(other, "job.toml:1:");
  EXPECT_CONTAINS(other, "sweeps: unknown key");
  const std::string nested = job_error("[controller.rangs]\nleg_time = [1, 2]\n");
  EXPECT_CONTAINS(nested, "controller.rangs: unknown key; did you mean 'ranges'?");
}

TEST(ParseJobErrors, TableGivenAsAValue) {
  const std::string msg = job_error("sim = 5\n");
  EXPECT_CONTAINS(msg, "job.toml:1:");
  EXPECT_CONTAINS(msg, "sim: expected a table, got 5");
}

TEST(ParseJobErrors, WrongType) {
  const std::string msg = job_error("[sim]\n\ntimestep = \"fast\"\n");
  EXPECT_CONTAINS(msg, "job.toml:3:");
  EXPECT_CONTAINS(msg, "sim.timestep: expected a number in [1e-05, 0.05], got the string \"fast\"");
  const std::string boolean = job_error("[walker]\nbody_mass = true\n");
  EXPECT_CONTAINS(boolean, "job.toml:2:");
  EXPECT_CONTAINS(boolean, "walker.body_mass: expected a number in [0.001, 10000], got true");
}

TEST(ParseJobErrors, OutOfRange) {
  const std::string iterations = job_error("[sim]\nsolver_iterations = 0\n");
  EXPECT_CONTAINS(iterations, "job.toml:2:");
  EXPECT_CONTAINS(iterations, "sim.solver_iterations: expected an integer in [1, 1000], got 0");
  const std::string timestep = job_error("[sim]\nmax_time = 10\ntimestep = -1\n");
  EXPECT_CONTAINS(timestep, "job.toml:3:");
  EXPECT_CONTAINS(timestep, "sim.timestep: expected a number in [1e-05, 0.05], got -1");
  const std::string too_big = job_error("[sim]\ntimestep = 1\n");
  EXPECT_CONTAINS(too_big, "job.toml:2:");
  EXPECT_CONTAINS(too_big, "sim.timestep: expected a number in [1e-05, 0.05], got 1");
}

TEST(ParseJobErrors, NonFiniteNumber) {
  const std::string msg = job_error("[sim]\nmax_time = inf\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "sim.max_time: expected a number in [0.01, 1e+06], got inf");
  const std::string nan_msg = job_error("[fitness]\nspeed_cap = nan\n");
  EXPECT_CONTAINS(nan_msg, "fitness.speed_cap: expected a number in");
}

TEST(ParseJobErrors, NonIntegerForIntegerKey) {
  const std::string msg = job_error("[sim]\nsolver_iterations = 2.5\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "sim.solver_iterations: expected an integer in [1, 1000], got 2.5");
}

// Bullet's solver ([sim] solver, sor, warm_starting, row_order): read, checked, and resolved
// only where one differs from Bullet's defaults, so that a job of before resolves as it did.
TEST(JobTables, SimSolverSettingsAreReadCheckedAndResolved) {
  const Job job = parse_job("[sim]\nsolver = \"nncg\"\nsor = 1.3\nwarm_starting = 0.0\n", "s.toml");
  EXPECT_EQ(job.eval.sim.solver, SolverKind::kNncg);
  EXPECT_EQ(job.eval.sim.sor, 1.3);
  EXPECT_EQ(job.eval.sim.warm_starting, 0.0);
  EXPECT_EQ(job.eval.sim.row_order, RowOrder::kFixed);
  const SolverSettings solver = job.eval.sim.solver_settings();
  EXPECT_EQ(solver.kind, SolverKind::kNncg);
  EXPECT_EQ(solver.iterations, 10);
  EXPECT_EQ(solver.sor, 1.3);
  const std::string resolved = resolved_toml(job);
  EXPECT_CONTAINS(resolved,
                  "solver = \"nncg\"\nsor = 1.3\nwarm_starting = 0.0\nrow_order = \"fixed\"\n");
  EXPECT_EQ(resolved_toml(parse_job(resolved, "r.toml")), resolved);
  const Job shuffled = parse_job("[sim]\nrow_order = \"randomized\"\n", "o.toml");
  EXPECT_EQ(shuffled.eval.sim.row_order, RowOrder::kRandomized);
  EXPECT_CONTAINS(resolved_toml(shuffled), "solver = \"sequential_impulse\"\nsor = 1.0\n");
  // The defaults, stated or not, resolve as before the keys existed.
  const std::string plain = resolved_toml(parse_job("", "p.toml"));
  for (const char* absent : {"\nsolver = ", "\nsor = ", "\nwarm_starting = ", "\nrow_order = "}) {
    EXPECT_EQ(plain.find(absent), std::string::npos) << absent;
  }
  EXPECT_EQ(resolved_toml(parse_job("[sim]\nsolver = \"sequential_impulse\"\nsor = 1.0\n"
                                    "warm_starting = 0.85\nrow_order = \"fixed\"\n",
                                    "d.toml")),
            plain);

  EXPECT_CONTAINS(job_error("[sim]\nsolver = \"pgs\"\n"),
                  "job.toml:2:10: sim.solver: expected one of 'sequential_impulse', 'nncg', got "
                  "the string \"pgs\"");
  EXPECT_CONTAINS(job_error("[sim]\nsor = 2.0\n"),
                  "job.toml:2:7: sim.sor: expected a number in [0.1, 1.9], got 2");
  EXPECT_CONTAINS(job_error("[sim]\nsor = 0\n"), "sim.sor: expected a number in [0.1, 1.9], got 0");
  EXPECT_CONTAINS(job_error("[sim]\nwarm_starting = 1.5\n"),
                  "job.toml:2:17: sim.warm_starting: expected a number in [0, 1], got 1.5");
  EXPECT_CONTAINS(job_error("[sim]\nwarm_starting = -0.1\n"),
                  "sim.warm_starting: expected a number in [0, 1], got -0.1");
  EXPECT_CONTAINS(job_error("[sim]\nrow_order = \"random\"\n"),
                  "job.toml:2:13: sim.row_order: expected one of 'fixed', 'randomized', got the "
                  "string \"random\"");
  EXPECT_CONTAINS(job_error("[sim]\nsolver = \"nncg\"\nrow_order = \"randomized\"\n"),
                  "job.toml:3:13: sim.row_order: \"randomized\" needs sim.solver = "
                  "\"sequential_impulse\": Bullet's NNCG solver keeps each row's conjugate "
                  "direction at the row's place in the order");
}

TEST(ParseJobErrors, UnknownControllerKind) {
  const std::string msg = job_error("[controller]\nkind = \"neural\"\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(
      msg,
      "controller.kind: expected one of 'seed', 'sine', 'linear', 'mlp', 'cpg', got the "
      "string \"neural\"");
  const std::string number = job_error("[controller]\nkind = 1\n");
  EXPECT_CONTAINS(number,
                  "controller.kind: expected one of 'seed', 'sine', 'linear', 'mlp', "
                  "'cpg', got 1");
}

// A plug-in's own check of the island settings runs when the job is read, where an island runs it.
TEST(ParseJobErrors, AMirroredStrategyRefusesAnOddPopulationAsTheJobIsRead) {
  for (const char* kind : {"openai_es", "pgpe"}) {
    EXPECT_CONTAINS(job_error(cat("[algorithm]\nkind = \"", kind, "\"\n[ga]\npopulation = 9\n")),
                    cat("job.toml: ga.population (or islands.population): algorithm kind \"", kind,
                        "\" evaluates mirrored pairs and needs an even population, got 9"));
  }
  EXPECT_NO_THROW(parse_job("[ga]\npopulation = 9\n", "job.toml"));
  EXPECT_CONTAINS(job_error("[islands]\ncount = 2\n[algorithm]\nislands = [\"ga\", \"pgpe\"]\n"
                            "[ga]\npopulation = 7\n"),
                  "needs an even population, got 7");
}

// A network's layers and inputs are read, checked and put in the sensor vector's order.
TEST(ParseJob, NetworkControllerKeysAreCheckedAndOrdered) {
  const Job job =
      parse_job("[controller]\nkind = \"mlp\"\nhidden = [32]\ninputs = [\"clock\", \"gravity\"]\n",
                "job.toml");
  EXPECT_EQ(job.eval.controller.hidden, std::vector<int>{32});
  EXPECT_EQ(job.eval.controller.inputs, (std::vector<Sensor>{Sensor::kGravity, Sensor::kClock}));
  EXPECT_EQ(job.eval.genes.size(), 32 * 6 + kJoints * 33 + 1);
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"mlp\"\nhidden = [0]\n"),
                  "controller.hidden[0]: expected a layer width in [1, 1024], got 0");
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"mlp\"\nhidden = []\n"),
                  "controller.hidden: expected an array of 1 to 8");
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"sine\"\nhidden = [8]\n"),
                  "controller.hidden: applies to kind 'mlp', not to 'sine'");
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"cpg\"\ninputs = [\"clock\"]\n"),
                  "controller.inputs: applies to kinds 'linear' and 'mlp', not to 'cpg'");
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"linear\"\ninputs = [\"eyes\"]\n"),
                  "controller.inputs[0]: expected one of 'joint_angles', 'joint_velocities'");
  EXPECT_CONTAINS(job_error("[controller]\nkind = \"linear\"\ninputs = [\"height\", \"height\"]\n"),
                  "controller.inputs: names \"height\" twice");
  // A weight's range is set by its quoted name.
  const Job ranged = parse_job(
      "[controller]\nkind = \"linear\"\n[controller.ranges]\n\"l1.front_left_shoulder.b\" = "
      "[-0.5, 0.5]\n",
      "job.toml");
  EXPECT_EQ(ranged.eval.genes.genes[ranged.eval.genes.find("l1.front_left_shoulder.b")].upper, 0.5);
  // The resolved job quotes it, lists only the ranges set of a network's hundreds, and reads back
  // as the same job.
  const std::string text = resolved_toml(ranged);
  EXPECT_CONTAINS(text, "\"l1.front_left_shoulder.b\" = [-0.5, 0.5]\n");
  EXPECT_EQ(text.find("l1.front_left_shoulder.w."), std::string::npos);
  expect_same_genes(parse_job(text, "resolved").eval.genes, ranged.eval.genes);
}

TEST(ParseJob, AlgorithmKindIsReadAndResolvedOnlyWhenNotTheGa) {
  const Job ga = parse_job("", "job.toml");
  EXPECT_EQ(ga.algorithm.kind, algorithm_kind<GaPlugin>());
  EXPECT_EQ(resolved_toml(ga).find("[algorithm]"), std::string::npos);
  const Job rs = parse_job("[algorithm]\nkind = \"random_search\"\n", "job.toml");
  EXPECT_EQ(rs.algorithm.kind, algorithm_kind<RandomSearchPlugin>());
  EXPECT_CONTAINS(resolved_toml(rs), "\n[algorithm]\nkind = \"random_search\"\n");
  EXPECT_EQ(parse_job(resolved_toml(rs), "resolved.toml").algorithm.kind,
            algorithm_kind<RandomSearchPlugin>());
  EXPECT_EQ(compare_jobs(resolved_toml(ga), resolved_toml(rs)).other,
            (std::vector<std::string>{"algorithm.kind"}));
  // The choices are the registry's, in its order.
  std::string names;
  for (std::string_view name : algorithm_kind_names()) names += cat("'", name, "', ");
  EXPECT_CONTAINS(job_error("[algorithm]\nkind = \"cma\"\n"),
                  cat("algorithm.kind: expected one of ", names, "got the string \"cma\""));
}

TEST(ParseJobErrors, WrongArrayLength) {
  const std::string msg = job_error("[walker]\nbody_size = [1, 2]\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "walker.body_size: expected an array of 3 numbers, got an array of 2");
  const std::string scalar = job_error("[walker]\nleg_attach = 0.4\n");
  EXPECT_CONTAINS(scalar, "walker.leg_attach: expected an array of 3 numbers, got 0.4");
}

TEST(ParseJobErrors, BadArrayElementNamesItsIndex) {
  const std::string msg = job_error("[walker]\nbody_size = [1, 0.2, \"wide\"]\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "walker.body_size[2]: expected a number in [0.001, 100], got the string");
}

TEST(ParseJobErrors, JointLimitsMustContainZero) {
  const std::string positive = job_error("[walker]\nshoulder_limits = [10, 80]\n");
  EXPECT_CONTAINS(positive, "job.toml:2:");
  EXPECT_CONTAINS(positive,
                  "walker.shoulder_limits: expected [lower, upper] degrees with "
                  "lower <= 0 <= upper and lower < upper");
  EXPECT_CONTAINS(positive, "got [10, 80]");
  const std::string negative = job_error("[walker]\n\nelbow_limits = [-90, -1]\n");
  EXPECT_CONTAINS(negative, "job.toml:3:");
  EXPECT_CONTAINS(negative, "walker.elbow_limits: expected [lower, upper] degrees");
  EXPECT_CONTAINS(negative, "got [-90, -1]");
  const std::string empty = job_error("[walker]\nelbow_limits = [0, 0]\n");
  EXPECT_CONTAINS(empty, "walker.elbow_limits: expected [lower, upper] degrees");
  const std::string beyond = job_error("[walker]\nelbow_limits = [-180, 10]\n");
  EXPECT_CONTAINS(beyond, "walker.elbow_limits[0]: expected a number in [-170, 170], got -180");
}

TEST(ParseJobErrors, RangeForUnknownGeneWithSuggestion) {
  const std::string msg = job_error("[controller.ranges]\nshoulder_sprign = [100, 200]\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg,
                  "controller.ranges.shoulder_sprign: no such gene for controller kind 'seed'; "
                  "did you mean 'shoulder_spring'?");
  // A seed gene is not a gene of the sine controller.
  const std::string sine =
      job_error("[controller]\nkind = \"sine\"\n[controller.ranges]\nleg_time = [1, 2]\n");
  EXPECT_CONTAINS(sine, "job.toml:4:");
  EXPECT_CONTAINS(sine, "controller.ranges.leg_time: no such gene for controller kind 'sine'");
}

TEST(ParseJobErrors, RangeWithLowerAboveUpper) {
  const std::string msg = job_error("[controller.ranges]\n\nshoulder_spring = [200, 100]\n");
  EXPECT_CONTAINS(msg, "job.toml:3:");
  EXPECT_CONTAINS(msg,
                  "controller.ranges.shoulder_spring: expected [lower, upper] with "
                  "lower <= upper, got [200, 100]");
}

TEST(ParseJobErrors, RangeOutsideAdmissibleBounds) {
  const std::string msg = job_error("[controller.ranges]\nshoulder_front = [-200, 0]\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg,
                  "controller.ranges.shoulder_front[0]: expected a number in [-75, 75], "
                  "got -200");
  const std::string gain = job_error("[controller.ranges]\nelbow_damper = [-1, 10]\n");
  EXPECT_CONTAINS(gain, "controller.ranges.elbow_damper[0]: expected a number in [0, 500]");
  const std::string length = job_error("[controller.ranges]\nleg_time = [1]\n");
  EXPECT_CONTAINS(length, "controller.ranges.leg_time: expected an array of 2 numbers");
}

TEST(ParseJobErrors, RangeOnALegOrderGeneIsRefused) {
  const std::string msg = job_error("[controller.ranges]\nleg_order_2 = [0, 3]\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg,
                  "controller.ranges.leg_order_2: is part of a permutation block, whose "
                  "range is fixed");
}

TEST(ParseJobErrors, MalformedToml) {
  const std::string msg = job_error("[sim]\ntimestep = = 0.01\n");
  EXPECT_CONTAINS(msg, "job.toml:2:");
  EXPECT_CONTAINS(msg, "not valid TOML");
  const std::string unclosed = job_error("[sim]\nmax_time = 10\n[walker\n");
  EXPECT_CONTAINS(unclosed, "job.toml:3:");
  EXPECT_CONTAINS(unclosed, "not valid TOML");
  const std::string duplicate = job_error("[sim]\nmax_time = 10\nmax_time = 20\n");
  EXPECT_CONTAINS(duplicate, "job.toml:3:");
  EXPECT_CONTAINS(duplicate, "not valid TOML");
}

std::string override_error(const std::vector<std::string>& overrides) {
  return error_of([&] { parse_job("[ga]\npopulation = 10\n", "job.toml", overrides); });
}

// --set KEY=VALUE is read as the TOML line `KEY = VALUE`: whitespace around the key is allowed,
// parts may be quoted, and a value that is not TOML is a string.
TEST(Overrides, AreReadAsTomlAssignments) {
  const Job spaced = parse_job("", "job.toml", {" ga.population = 12", "\tga.elitism=3"});
  EXPECT_EQ(spaced.island.population, 12);
  EXPECT_EQ(spaced.island.elitism, 3);
  const Job quoted = parse_job("[sweep]\nrepeats = 2\n", "job.toml",
                               {"sweep.\"ga.population\"=[6, 8]", "\"run\".name=q"});
  ASSERT_EQ(quoted.sweep.axes.size(), 1u);
  EXPECT_EQ(quoted.sweep.axes[0].key, "ga.population");
  EXPECT_EQ(quoted.sweep.axes[0].values, (std::vector<std::string>{"6", "8"}));
  EXPECT_EQ(quoted.run.name, "q");
  // An inline table replaces the table it names.
  const Job ranges = parse_job("[controller.ranges]\nleg_time = [1.0, 2.0]\n", "job.toml",
                               {"controller.ranges={shoulder_spring=[20, 30]}"});
  EXPECT_EQ(ranges.eval.genes.genes[0].lower, 20);
  EXPECT_EQ(ranges.eval.genes.genes[9].lower, 0.2);  // leg_time back at its default
}

// What is wrong with an override is said of the override, never of the job file.
TEST(Overrides, ErrorsNameTheOverride) {
  EXPECT_CONTAINS(override_error({"gaa.population=5"}),
                  "--set gaa.population=5: gaa: unknown key; did you mean 'ga'?");
  EXPECT_CONTAINS(override_error({"ga.populaton=5"}),
                  "--set ga.populaton=5: ga.populaton: unknown key; did you mean 'population'?");
  EXPECT_CONTAINS(override_error({"ga..population=5"}),
                  "--set ga..population=5: 'ga..population' is not a key");
  EXPECT_CONTAINS(override_error({"ga.population.x=5"}),
                  "--set ga.population.x=5: 'ga.population' is not a table");
  EXPECT_CONTAINS(override_error({"=5"}), "expected KEY=VALUE");
  EXPECT_CONTAINS(override_error({"ga.population"}), "expected KEY=VALUE");
  EXPECT_CONTAINS(override_error({"ga.population=\"x"}), "--set ga.population=\"x:");
}

TEST(RunNames, MustBePlainDirectoryNames) {
  for (const char* name : {"seed", "mutation_population", "a.b-c+d=e,f@g", "R2D2"}) {
    EXPECT_TRUE(plain_name(name)) << name;
  }
  for (const char* name : {"", ".", "..", ".hidden", "-rf", "a/b", "a\\b", "a b", "a\tb", "\x1b"}) {
    EXPECT_FALSE(plain_name(name)) << name;
  }
  EXPECT_FALSE(plain_name(std::string(kMaxNameLength + 1, 'a')));
  EXPECT_TRUE(plain_name(std::string(kMaxNameLength, 'a')));
}

TEST(SweepCount, IsArithmeticAndSaturates) {
  SweepConfig sweep;
  sweep.repeats = 3;
  EXPECT_EQ(sweep_point_count(sweep), 3u);
  sweep.axes.push_back({"ga.population", {"10", "20"}});
  sweep.axes.push_back({"ga.elitism", {"1", "2", "3"}});
  EXPECT_EQ(sweep_point_count(sweep), 18u);
  sweep.axes.assign(16, {"x", std::vector<std::string>(16, "1")});  // 2^64 combinations
  sweep.repeats = 1;
  EXPECT_EQ(sweep_point_count(sweep), kMaxSweepPoints + 1);
}

// How a job differs from a logged one decides whether a run resumes, extends or is refused.
TEST(CompareJobs, SortsTheKeysThatDiffer) {
  auto resolved = [](const std::vector<std::string>& overrides) {
    return resolved_toml(parse_job("", "job.toml", overrides));
  };
  const std::string base = resolved({});
  EXPECT_TRUE(compare_jobs(base, base).none());
  const JobDifference d = compare_jobs(
      base, resolved({"parallel.threads=4", "run.output=elsewhere", "run.generations=500",
                      "run.fitness_threshold=1.5", "ga.elitism=2"}));
  EXPECT_EQ(d.neutral, (std::vector<std::string>{"parallel.threads", "run.output"}));
  EXPECT_EQ(d.extent, (std::vector<std::string>{"run.fitness_threshold", "run.generations"}));
  EXPECT_EQ(d.other, (std::vector<std::string>{"ga.elitism"}));
  EXPECT_FALSE(compare_jobs(base, base + "# a comment\n").other.empty());
  // A budget only says how far a run goes: its log extends to one.
  EXPECT_EQ(compare_jobs(base, resolved({"run.evaluations=1000"})).extent,
            (std::vector<std::string>{"run.evaluations", "run.generations"}));
  EXPECT_EQ(
      compare_jobs(resolved({"run.evaluations=1000"}), resolved({"run.evaluations=2000"})).extent,
      (std::vector<std::string>{"run.evaluations"}));
  // The table of an algorithm no island runs changes no run; one an island runs, or builds on
  // (CMA-ME on [map_elites]), does.
  const auto job = [](const std::vector<std::string>& overrides) {
    return parse_job("", "job.toml", overrides);
  };
  EXPECT_EQ(compare_jobs(job({}), job({"cmaes.sigma0=0.5"})).neutral,
            (std::vector<std::string>{"cmaes.sigma0"}));
  EXPECT_EQ(compare_jobs(job({"algorithm.kind=\"cmaes\""}),
                         job({"algorithm.kind=\"cmaes\"", "cmaes.sigma0=0.5"}))
                .other,
            (std::vector<std::string>{"cmaes.sigma0"}));
  EXPECT_EQ(compare_jobs(
                job({"algorithm.kind=\"cma_me\"", "ga.population=30"}),
                job({"algorithm.kind=\"cma_me\"", "ga.population=30", "map_elites.qd_offset=-1"}))
                .other,
            (std::vector<std::string>{"map_elites.qd_offset"}));
}

// run.evaluations: absent from the resolved job unless set (so a job without a budget resolves
// as it did before the key), and where set without run.generations, the budget alone decides.
TEST(ParseJob, ABudgetOfEvaluationsLiftsTheDefaultGenerations) {
  const Job plain = parse_job("", "job.toml");
  EXPECT_EQ(plain.run.evaluations, 0);
  EXPECT_EQ(plain.run.generations, 300);
  EXPECT_EQ(resolved_toml(plain).find("evaluations"), std::string::npos);
  const Job budget = parse_job("[run]\nevaluations = 5000\n", "job.toml");
  EXPECT_EQ(budget.run.evaluations, 5000);
  EXPECT_EQ(budget.run.generations, kMaxGenerations);
  EXPECT_NE(resolved_toml(budget).find("evaluations = 5000\n"), std::string::npos);
  const Job both = parse_job("[run]\nevaluations = 5000\ngenerations = 20\n", "job.toml");
  EXPECT_EQ(both.run.generations, 20);
  EXPECT_EQ(run_limits(resolved_toml(both)).evaluations, 5000);
  EXPECT_EQ(run_limits(resolved_toml(both)).generations, 20);
  EXPECT_EQ(run_limits(resolved_toml(plain)).evaluations, 0);
  EXPECT_STREQ(reached_limit(both.run, 0.5, 5000, 3), "evaluations");
  EXPECT_STREQ(reached_limit(both.run, 0.95, 5000, 3), "fitness_threshold");
  EXPECT_STREQ(reached_limit(both.run, 0.5, 4999, 20), "generations");
  EXPECT_STREQ(reached_limit(both.run, 0.5, 4999, 19), "");
  try {
    parse_job("[run]\nevaluations = -5\n", "job.toml");
    ADD_FAILURE() << "a negative budget was accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "job.toml:2:15: run.evaluations: expected an integer in [0, 1125899906842624], "
                 "got -5");
  }
}

TEST(LoadJob, ReadsARealFile) {
  constexpr std::string_view kText = "[sim]\nmax_time = 30\n\n[controller]\nkind = \"sine\"\n";
  const TempFile file("evowalk_test_job_reads.toml", kText);
  const Job job = load_job(file.path());
  EXPECT_EQ(job.path, file.path());
  EXPECT_EQ(job.text, kText);
  EXPECT_EQ(job.eval.sim.max_time, 30.0);
  EXPECT_EQ(job.eval.controller.kind, ControllerKind::kSine);
  EXPECT_EQ(job.eval.genes.size(), 3 * kJoints + 1);
}

TEST(LoadJob, ErrorsNameTheFilePathAndLine) {
  const TempFile file("evowalk_test_job_errors.toml", "[sim]\nmax_time = 30\nsteps = 5\n");
  const std::string msg = error_of([&] { load_job(file.path()); });
  EXPECT_CONTAINS(msg, file.path() + ":3:");
  EXPECT_CONTAINS(msg, "sim.steps: unknown key");
}

TEST(LoadJob, MissingFile) {
  const std::string path =
      (std::filesystem::path(::testing::TempDir()) / "evowalk_no_such_dir" / "job.toml").string();
  const std::string msg = error_of([&] { load_job(path); });
  EXPECT_CONTAINS(msg, path + ": cannot open");
}

TEST(LoadJob, DirectoryIsNotAJobFile) {
  const std::string dir = ::testing::TempDir();
  const std::string msg = error_of([&] { load_job(dir); });
  EXPECT_CONTAINS(msg, dir);
}

}  // namespace
// The island-level settings read the same from [islands] as from [ga], where they were first
// spelled, resolve (and so are logged) in [ga] as before, and are refused in both at once.
TEST(ParseJob, IslandSettingsAreReadFromIslandsOrFromTheirFirstSpellingInGa) {
  const Job old = parse_job("[ga]\npopulation = 12\nelitism = 2\nreevaluate_elites = true\n", "a");
  const Job now =
      parse_job("[islands]\npopulation = 12\nelitism = 2\nreevaluate_elites = true\n", "b");
  EXPECT_EQ(now.island, old.island);
  EXPECT_EQ(now.island.population, 12);
  EXPECT_EQ(resolved_toml(now), resolved_toml(old));
  EXPECT_CONTAINS(resolved_toml(now), "[ga]\npopulation = 12\nelitism = 2\ntournament_size = 3");
  EXPECT_TRUE(compare_jobs(resolved_toml(old), resolved_toml(now)).none());
  EXPECT_CONTAINS(job_error("[ga]\npopulation = 12\n[islands]\npopulation = 10\n"),
                  "job.toml:4:14: islands.population: is also given as ga.population; give one");
  EXPECT_CONTAINS(job_error("[islands]\npopulation = 4\nelitism = 4\n"),
                  "islands.elitism: must be smaller than islands.population (4), got 4");
  EXPECT_CONTAINS(job_error("[islands]\npopulation = 6\n[ga]\ntournament_size = 7\n"),
                  "ga.tournament_size: must not exceed islands.population (6), got 7");
  EXPECT_CONTAINS(job_error("[islands]\npopulation = 4\nelitism = 3\nmigrants = 2\ncount = 2\n"),
                  "do not fit in islands.population - islands.elitism = 1");
}

// jobs/defaults.toml names every key there is, no more and no less.
TEST(ShippedJobs, DefaultsFileNamesEveryKey) {
  std::ifstream in(std::string(EVOWALK_SOURCE_DIR) + "/jobs/defaults.toml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> known;
  for (const auto& [key, value] : job_keys(parse_job("", "empty.toml"))) known.push_back(key);
  EXPECT_EQ(keys_written(text), known);
}

// jobs/README.md, the key reference, has a row for every key of every table (the tables whose
// header is "| key | meaning | default | range |", under a heading "### `[table]`"), and no row
// for a key there is not. [sweep] and [controller.ranges] hold keys of the user's choosing.
TEST(ShippedJobs, TheKeyReferenceHasARowForEveryKey) {
  std::ifstream in(std::string(EVOWALK_SOURCE_DIR) + "/jobs/README.md");
  std::vector<std::string> documented;
  std::string line, table;
  bool in_keys = false;
  while (std::getline(in, line)) {
    if (line.rfind("### `[", 0) == 0) {
      table = line.substr(6, line.find("]`") - 6);
      in_keys = false;
    } else if (line.rfind("| key | meaning | default | range |", 0) == 0) {
      in_keys = true;
    } else if (!in_keys || line.rfind("|---", 0) == 0) {
      continue;
    } else if (line.rfind("| ", 0) != 0) {
      in_keys = false;
    } else if (table != "sweep") {
      const std::string cell = line.substr(2, line.find(" |", 2) - 2);
      std::size_t from = 0;
      for (std::size_t comma; (comma = cell.find(", ", from)) != std::string::npos;
           from = comma + 2) {
        documented.push_back(table + "." + cell.substr(from, comma - from));
      }
      documented.push_back(table + "." + cell.substr(from));
    }
  }
  std::sort(documented.begin(), documented.end());
  std::vector<std::string> known;
  for (const auto& [key, value] : job_keys(parse_job("", "empty.toml"))) {
    if (key.rfind("controller.ranges.", 0) != 0) known.push_back(key);
  }
  EXPECT_EQ(documented, known);
}

// A number as jobs/README.md writes one: 0.3, -1e12, 1,000, 10^7, 2^50, 10^-6 or 1/240;
// nullopt for anything else (prose, a key's name).
std::optional<double> readme_number(std::string text) {
  text.erase(std::remove(text.begin(), text.end(), ','), text.end());
  if (!text.empty() && text[0] == '-') {
    const auto magnitude = readme_number(text.substr(1));
    return magnitude ? std::optional<double>(-*magnitude) : std::nullopt;
  }
  const auto plain = [](const std::string& t) -> std::optional<double> {
    if (t.empty() || t.find_first_not_of("+-0123456789.e") != std::string::npos) return {};
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    return end == t.c_str() + t.size() ? std::optional<double>(v) : std::nullopt;
  };
  for (char op : {'^', '/'}) {
    const std::size_t at = text.find(op);
    if (at == std::string::npos) continue;
    const auto a = plain(text.substr(0, at)), b = plain(text.substr(at + 1));
    if (!a || !b) return {};
    return op == '^' ? std::pow(*a, *b) : *a / *b;
  }
  return plain(text);
}

// jobs/README.md's default and range of every key agree with its field table, wherever the
// table writes them as a value ("0.3", "\"ga\"", "1 .. 10^7"; prose such as "population - 1" is
// read by people, not here).
TEST(ShippedJobs, TheKeyReferenceStatesTheDefaultsAndRangesOfTheFieldTables) {
  std::map<std::string, KeySpec> specs;
  for (const KeySpec& spec : key_specs()) specs[spec.key] = spec;
  std::ifstream in(std::string(EVOWALK_SOURCE_DIR) + "/jobs/README.md");
  std::string line, table;
  bool in_keys = false;
  int defaults = 0, ranges = 0;
  while (std::getline(in, line)) {
    if (line.rfind("### `[", 0) == 0) {
      table = line.substr(6, line.find("]`") - 6);
      in_keys = false;
      continue;
    }
    if (line.rfind("| key | meaning | default | range |", 0) == 0) in_keys = true;
    if (!in_keys || line.rfind("| ", 0) != 0 || line.rfind("| key |", 0) == 0) continue;
    std::vector<std::string> cells;
    for (std::size_t from = 2, bar; (bar = line.find(" | ", from)) != std::string::npos;
         from = bar + 3) {
      cells.push_back(line.substr(from, bar - from));
    }
    cells.push_back(line.substr(line.rfind(" | ") + 3, line.size() - line.rfind(" | ") - 5));
    if (cells.size() != 4 || cells[0].find(", ") != std::string::npos) continue;
    const auto it = specs.find(table + "." + cells[0]);
    if (it == specs.end()) continue;
    const KeySpec& spec = it->second;
    const std::string& shown = cells[2];
    const auto number = readme_number(shown);
    if (number) {
      EXPECT_EQ(*number, std::strtod(spec.fallback.c_str(), nullptr)) << spec.key;
      ++defaults;
    } else if (shown == spec.fallback || (shown.front() == '"' && shown.back() == '"') ||
               shown == "true" || shown == "false") {
      EXPECT_EQ(shown, spec.fallback) << spec.key;
      ++defaults;
    }
    const std::string& range = cells[3];
    const std::size_t dots = range.find(" .. ");
    if (dots == std::string::npos || !spec.range) continue;
    std::string upper = range.substr(dots + 4);
    upper = upper.substr(0, std::min({upper.find(','), upper.find(';'), upper.find(' ')}));
    const auto lo = readme_number(range.substr(0, dots)), hi = readme_number(upper);
    if (!lo || !hi) continue;
    EXPECT_EQ(*lo, (*spec.range)[0]) << spec.key << ": " << range;
    EXPECT_EQ(*hi, (*spec.range)[1]) << spec.key << ": " << range;
    ++ranges;
  }
  // Most keys state both as values: a table that stopped parsing would show here.
  EXPECT_GE(defaults, 70);
  EXPECT_GE(ranges, 50);
  std::cout << defaults << " defaults and " << ranges << " ranges checked\n";
}

// The shipped jobs/defaults.toml documents every key at its default: it must stay true.
TEST(ShippedJobs, DefaultsFileResolvesToTheBuiltInDefaults) {
  const Job job = load_job(std::string(EVOWALK_SOURCE_DIR) + "/jobs/defaults.toml");
  const Job dj = parse_job("", "empty.toml");
  EXPECT_EQ(resolved_toml(job), resolved_toml(dj));
  EXPECT_EQ(job.run.name, dj.run.name);
  EXPECT_EQ(job.island.population, dj.island.population);
  EXPECT_EQ(job.parallel.threads, dj.parallel.threads);
  const EvalSettings d = default_settings();
  const EvalSettings& e = job.eval;
  EXPECT_EQ(e.sim.timestep, d.sim.timestep);
  EXPECT_EQ(e.sim.solver_iterations, d.sim.solver_iterations);
  EXPECT_EQ(e.sim.max_time, d.sim.max_time);
  EXPECT_EQ(e.sim.progress_window, d.sim.progress_window);
  EXPECT_EQ(e.sim.progress_min, d.sim.progress_min);
  EXPECT_EQ(e.sim.blowup_speed, d.sim.blowup_speed);
  EXPECT_EQ(e.fitness.target_distance, d.fitness.target_distance);
  EXPECT_EQ(e.fitness.speed_cap, d.fitness.speed_cap);
  EXPECT_EQ(e.fitness.distance_weight, d.fitness.distance_weight);
  EXPECT_EQ(e.fitness.speed_weight, d.fitness.speed_weight);
  const WalkerSpec& w = e.walker;
  const WalkerSpec& dw = d.walker;
  EXPECT_EQ(w.body_size, dw.body_size);
  EXPECT_EQ(w.body_mass, dw.body_mass);
  EXPECT_EQ(w.head_radius, dw.head_radius);
  EXPECT_EQ(w.head_length, dw.head_length);
  EXPECT_EQ(w.head_mass, dw.head_mass);
  EXPECT_EQ(w.upper_leg_length, dw.upper_leg_length);
  EXPECT_EQ(w.upper_leg_width, dw.upper_leg_width);
  EXPECT_EQ(w.upper_leg_mass, dw.upper_leg_mass);
  EXPECT_EQ(w.lower_leg_length, dw.lower_leg_length);
  EXPECT_EQ(w.lower_leg_width, dw.lower_leg_width);
  EXPECT_EQ(w.lower_leg_mass, dw.lower_leg_mass);
  EXPECT_EQ(w.leg_attach, dw.leg_attach);
  EXPECT_EQ(w.shoulder_limits, dw.shoulder_limits);
  EXPECT_EQ(w.elbow_limits, dw.elbow_limits);
  EXPECT_EQ(w.torque_limit, dw.torque_limit);
  EXPECT_EQ(w.ground_friction, dw.ground_friction);
  EXPECT_EQ(w.leg_friction, dw.leg_friction);
  EXPECT_EQ(w.body_friction, dw.body_friction);
  EXPECT_EQ(e.controller.kind, d.controller.kind);
  EXPECT_EQ(e.controller.reach_tolerance, d.controller.reach_tolerance);
  EXPECT_EQ(e.controller.sine_spring, d.controller.sine_spring);
  EXPECT_EQ(e.controller.sine_damper, d.controller.sine_damper);
  ASSERT_EQ(e.genes.size(), d.genes.size());
  for (int k = 0; k < d.genes.size(); ++k) {
    const auto uk = static_cast<std::size_t>(k);
    EXPECT_EQ(e.genes.genes[uk].lower, d.genes.genes[uk].lower) << d.genes.genes[uk].name;
    EXPECT_EQ(e.genes.genes[uk].upper, d.genes.genes[uk].upper) << d.genes.genes[uk].name;
  }
}

TEST(ShippedJobs, SineJobSelectsTheSineController) {
  const Job job = load_job(std::string(EVOWALK_SOURCE_DIR) + "/jobs/sine.toml");
  EXPECT_EQ(job.eval.controller.kind, ControllerKind::kSine);
  EXPECT_EQ(job.eval.genes.size(), 25);
}

// Every shipped job, and every point of every shipped sweep, is valid as shipped.
TEST(ShippedJobs, EveryJobAndSweepPointIsValid) {
  int jobs = 0;
  int sweeps = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(std::string(EVOWALK_SOURCE_DIR) + "/jobs")) {
    if (entry.path().extension() != ".toml") continue;
    SCOPED_TRACE(entry.path().string());
    const Job job = load_job(entry.path().string());
    ++jobs;
    if (job.sweep.enabled) {
      ++sweeps;
      EXPECT_GT(sweep_points(job).size(), 1u);
    }
  }
  EXPECT_GE(jobs, 12);
  EXPECT_GE(sweeps, 3);  // mutation_population, topology_study, tiny_sweep
}

// Every task of the suite states its evaluation budget, and states it right: islands x (population
// + (generations - 1) x (population - elitism)) evaluations, each of scenarios.count episodes.
TEST(ShippedJobs, EveryTaskStatesItsBudget) {
  const std::vector<std::string> tasks = {"flat_speed", "rough_speed", "push_recovery",
                                          "efficient"};
  for (const std::string& name : tasks) {
    SCOPED_TRACE(name);
    const Job job = load_job(std::string(EVOWALK_SOURCE_DIR) + "/jobs/tasks/" + name + ".toml");
    EXPECT_EQ(job.run.name, name);
    const long long evaluations =
        static_cast<long long>(job.islands.count) *
        (job.island.population + static_cast<long long>(job.run.generations - 1) *
                                     (job.island.population - job.island.elitism));
    std::string budget = " = " + std::to_string(evaluations) + " evaluations";
    if (job.eval.scenarios.count > 1) {
      budget += " (" + std::to_string(evaluations * job.eval.scenarios.count) + " episodes";
    }
    EXPECT_CONTAINS(job.text, "# Budget: ");
    EXPECT_CONTAINS(job.text, budget);
    // No threshold ends a task early: every run spends its whole budget.
    EXPECT_GE(job.run.fitness_threshold, 1e9);
  }
}

// Every shipped job but the defaults names its run, so that no two share an output directory.
TEST(ShippedJobs, EveryJobNamesItsRunAndNoTwoShareAName) {
  std::set<std::string> names;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(std::string(EVOWALK_SOURCE_DIR) + "/jobs")) {
    if (entry.path().extension() != ".toml" || entry.path().filename() == "defaults.toml") {
      continue;
    }
    SCOPED_TRACE(entry.path().string());
    const Job job = load_job(entry.path().string());
    EXPECT_NE(job.run.name, RunConfig{}.name);
    EXPECT_TRUE(names.insert(job.run.name).second) << job.run.name << " is used twice";
  }
}

}  // namespace evowalk
