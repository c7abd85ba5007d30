// Terrain, perturbations, scenario sets and the fitness kinds: pure functions of their keys and
// seeds, and what they do to an episode.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "episode.hpp"
#include "error.hpp"
#include "job.hpp"
#include "test_support.hpp"

namespace evowalk {
namespace {

using testing::bits;
using testing::random_genomes;

TerrainConfig rough(double amplitude = 0.1) {
  TerrainConfig t;
  t.kind = TerrainKind::kRough;
  t.amplitude = amplitude;
  t.length = 20;
  t.width = 4;
  return t;
}

// Each job text of `bad` is refused with an error that contains its message.
void expect_refused(const std::vector<std::pair<std::string, std::string>>& bad) {
  for (const auto& [text, message] : bad) {
    try {
      parse_job(text, "bad.toml");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

TEST(Terrain, RoughGroundIsAPureFunctionOfItsKeysAndSeed) {
  const TerrainConfig c = rough();
  const Terrain a = make_terrain(c, 7);
  const Terrain b = make_terrain(c, 7);
  ASSERT_TRUE(a.has_grid());
  ASSERT_EQ(a.heights.size(), b.heights.size());
  EXPECT_EQ(std::memcmp(a.heights.data(), b.heights.data(), a.heights.size() * sizeof(double)), 0);
  const Terrain other = make_terrain(c, 8);
  EXPECT_NE(std::memcmp(a.heights.data(), other.heights.data(), a.heights.size() * sizeof(double)),
            0);
  // Flat before the start, never above the amplitude, and not flat after the fade-in.
  double highest = 0;
  for (int k = 0; k < a.nz; ++k) {
    for (int i = 0; i < a.nx; ++i) {
      const double x = a.x0 + i * a.cell;
      const double h = a.heights[static_cast<std::size_t>(k * a.nx + i)];
      if (x <= c.start) {
        EXPECT_EQ(h, 0.0) << x;
      }
      EXPECT_LE(std::abs(h), c.amplitude + 1e-12);
      if (x > c.start + c.wavelength) highest = std::max(highest, std::abs(h));
    }
  }
  EXPECT_GT(highest, 0.3 * c.amplitude);
  EXPECT_GE(a.x0 + (a.nx - 1) * a.cell, c.start + c.length);
}

TEST(Terrain, SlopeRisesAtItsAngleAfterTheStart) {
  TerrainConfig c;
  c.kind = TerrainKind::kSlope;
  c.angle = 5;
  const Terrain t = make_terrain(c, 1);
  EXPECT_EQ(t.grid_height(c.start - 0.5, 0), 0.0);
  EXPECT_NEAR(t.grid_height(c.start + 10, 0.3), 10 * std::tan(5 * std::numbers::pi / 180), 1e-9);
}

TEST(Terrain, StepsAreSlabsAcrossTheWidthAtTheirSpacing) {
  TerrainConfig c;
  c.kind = TerrainKind::kSteps;
  c.length = 10;
  const Terrain t = make_terrain(c, 1);
  EXPECT_FALSE(t.has_grid());
  ASSERT_EQ(t.boxes.size(), 7u);  // at 1.5, 3, ..., 10.5; the last ends by 11.5
  for (std::size_t k = 0; k < t.boxes.size(); ++k) {
    const TerrainBox& box = t.boxes[k];
    EXPECT_DOUBLE_EQ(box.centre[0] - box.half[0], c.start + static_cast<double>(k) * 1.5);
    EXPECT_DOUBLE_EQ(2 * box.half[1], c.step_height);
    EXPECT_DOUBLE_EQ(box.centre[1], c.step_height / 2);
    EXPECT_DOUBLE_EQ(2 * box.half[2], c.width);
  }
}

TEST(Terrain, ObstaclesLieInsideTheAreaAndFollowTheSeed) {
  TerrainConfig c = rough();
  c.obstacles = 50;
  const Terrain a = make_terrain(c, 3);
  ASSERT_EQ(a.boxes.size(), 50u);
  for (const TerrainBox& box : a.boxes) {
    EXPECT_GE(box.centre[0] - box.half[0], c.start);
    EXPECT_LE(box.centre[0] + box.half[0], c.start + c.length);
    EXPECT_LE(std::abs(box.centre[2]) + box.half[2], c.width / 2);
    // Resting on the ground: its bottom no higher than the ground under its middle.
    EXPECT_LE(box.centre[1] - box.half[1], a.grid_height(box.centre[0], box.centre[2]) + 1e-12);
  }
  EXPECT_NE(bits(make_terrain(c, 4).boxes[0].centre[0]), bits(a.boxes[0].centre[0]));
}

EvalSettings sine_settings() {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kSine;
  s.genes = gene_spec(s.controller, s.walker);
  s.sim.progress_window = 0;
  s.sim.max_time = 4;
  return s;
}

// A height grid of zeros is where the plane is: a walker stands on it at the same height.
TEST(Terrain, AGridOfZerosHoldsTheWalkerWhereThePlaneDoes) {
  EvalSettings s = sine_settings();
  Genome still(static_cast<std::size_t>(s.genes.size()), 0.0);
  still.back() = 1.0;
  const EvalResult plane = evaluate(s, still);
  s.terrain = rough(0.0);
  for (const TerrainCollision c : {TerrainCollision::kTriangles, TerrainCollision::kVertices}) {
    s.terrain.collision = c;
    const Scenario grid = scenario_of(s, 1, 0, 0);
    ASSERT_TRUE(grid.terrain && grid.terrain->has_grid());
    const EvalResult on_grid = evaluate(s, still, grid);
    EXPECT_NEAR(on_grid.mean_height, plane.mean_height, 2e-3)
        << kTerrainCollisionNames[static_cast<int>(c)].name;
    EXPECT_NEAR(on_grid.min_height, plane.min_height, 2e-3)
        << kTerrainCollisionNames[static_cast<int>(c)].name;
  }
}

// The sine walker's settings on rough ground 0.15 m high that starts 0.2 m ahead of it.
EvalSettings on_rough_ground() {
  EvalSettings s = sine_settings();
  s.terrain = rough(0.15);
  s.terrain.start = 0.2;
  return s;
}

TEST(Scenario, EpisodesOnRoughGroundReplayBitForBitAndDependOnTheScenario) {
  EvalSettings s = on_rough_ground();
  s.perturbation.push_impulse = 4;
  s.perturbation.push_interval = 1;
  s.perturbation.target_noise = 2;
  const Genome g = random_genomes(s.genes, 1, 5)[0];
  const EvalResult a = evaluate(s, g, scenario_of(s, 9, 0, 0));
  const EvalResult b = evaluate(s, g, scenario_of(s, 9, 0, 0));  // a fresh terrain, same keys
  EXPECT_EQ(bits(a.fitness), bits(b.fitness));
  EXPECT_EQ(bits(a.energy), bits(b.energy));
  EXPECT_EQ(bits(a.mean_tilt), bits(b.mean_tilt));
  const EvalResult other = evaluate(s, g, scenario_of(s, 9, 1, 0));
  EXPECT_NE(bits(a.energy), bits(other.energy));
}

TEST(Scenario, GridContactsOfVerticesReplayBitForBitAndDifferFromBulletsTriangles) {
  EvalSettings s = on_rough_ground();
  const Genome g = random_genomes(s.genes, 1, 5)[0];
  const EvalResult triangles = evaluate(s, g, scenario_of(s, 9, 0, 0));
  s.terrain.collision = TerrainCollision::kVertices;
  const EvalResult a = evaluate(s, g, scenario_of(s, 9, 0, 0));
  const EvalResult b = evaluate(s, g, scenario_of(s, 9, 0, 0));
  EXPECT_EQ(bits(a.fitness), bits(b.fitness));
  EXPECT_EQ(bits(a.energy), bits(b.energy));
  EXPECT_EQ(bits(a.mean_height), bits(b.mean_height));
  EXPECT_NE(bits(a.energy), bits(triangles.energy));
}

class PushCounter final : public StepObserver {
 public:
  void on_step(const StepView& view) override {
    if (view.push != std::array<double, 3>{}) {
      steps.push_back(view.step);
      magnitudes.push_back(std::hypot(view.push[0], view.push[1], view.push[2]));
      vertical.push_back(view.push[1]);
    }
  }
  std::vector<std::int64_t> steps;
  std::vector<double> magnitudes, vertical;
};

TEST(Perturbation, PushesComeEveryIntervalHorizontallyAndChangeTheEpisode) {
  EvalSettings s = sine_settings();
  const Genome g = random_genomes(s.genes, 1, 2)[0];
  const EvalResult calm = evaluate(s, g);
  s.perturbation.push_impulse = 5;
  s.perturbation.push_interval = 1;
  PushCounter pushes;
  const EvalResult pushed = evaluate(s, g, scenario_of(s, 1, 0, 0), &pushes);
  // 4 s at 240 steps/s: pushes at 1, 2 and 3 s, seen after the step they came before.
  EXPECT_EQ(pushes.steps, (std::vector<std::int64_t>{241, 481, 721}));
  for (double m : pushes.magnitudes) EXPECT_NEAR(m, 5.0, 1e-12);
  for (double v : pushes.vertical) EXPECT_EQ(v, 0.0);
  EXPECT_NE(bits(calm.energy), bits(pushed.energy));
  // Another scenario pushes in other directions.
  PushCounter elsewhere;
  evaluate(s, g, scenario_of(s, 2, 0, 0), &elsewhere);
  EXPECT_EQ(elsewhere.steps, pushes.steps);
}

TEST(Perturbation, TargetNoiseIsRepeatableAndChangesTheEpisode) {
  EvalSettings s = sine_settings();
  const Genome g = random_genomes(s.genes, 1, 3)[0];
  const EvalResult clean = evaluate(s, g);
  s.perturbation.target_noise = 3;
  const EvalResult a = evaluate(s, g, scenario_of(s, 1, 0, 0));
  const EvalResult b = evaluate(s, g, scenario_of(s, 1, 0, 0));
  EXPECT_EQ(bits(a.energy), bits(b.energy));
  EXPECT_NE(bits(a.energy), bits(clean.energy));
}

TEST(Scenario, RandomizedFrictionAndMassStayInTheirRangesAndFollowTheSeed) {
  EvalSettings s = sine_settings();
  s.perturbation.friction = {0.5, 1.5};
  s.perturbation.mass = {0.8, 1.2};
  double lowest = 2, highest = 0;
  for (int k = 0; k < 50; ++k) {
    const Scenario sc = scenario_of(s, 4, k, 0);
    EXPECT_GE(sc.friction_scale, 0.5);
    EXPECT_LT(sc.friction_scale, 1.5);
    EXPECT_GE(sc.mass_scale, 0.8);
    EXPECT_LT(sc.mass_scale, 1.2);
    lowest = std::min(lowest, sc.friction_scale);
    highest = std::max(highest, sc.friction_scale);
    EXPECT_EQ(bits(sc.friction_scale), bits(scenario_of(s, 4, k, 0).friction_scale));
  }
  EXPECT_LT(lowest, 0.7);
  EXPECT_GT(highest, 1.3);
  // A fixed set is the same in every generation; a redrawn one is not.
  EXPECT_EQ(scenario_of(s, 4, 0, 0).seed, scenario_of(s, 4, 0, 9).seed);
  s.scenarios.mode = ScenarioMode::kRedrawn;
  EXPECT_NE(scenario_of(s, 4, 0, 0).seed, scenario_of(s, 4, 0, 9).seed);
  // scenarios.seed, where given, replaces the run's seed.
  s.scenarios.seed = 77;
  EXPECT_EQ(scenario_of(s, 4, 0, 3).seed, scenario_of(s, 5, 0, 3).seed);
}

TEST(Scenario, AggregatesAsTheJobSays) {
  ScenarioConfig c;
  const std::vector<double> v = {3, 1, 2, 4};
  EXPECT_EQ(aggregate(c, v), 2.5);
  c.aggregate = Aggregate::kMin;
  EXPECT_EQ(aggregate(c, v), 1.0);
  c.aggregate = Aggregate::kQuantile;
  c.quantile = 0.25;  // numpy.quantile([3, 1, 2, 4], 0.25) = 1.75
  EXPECT_EQ(aggregate(c, v), 1.75);
  c.quantile = 1;
  EXPECT_EQ(aggregate(c, v), 4.0);
  c.quantile = 0;
  EXPECT_EQ(aggregate(c, v), 1.0);
}

TEST(Scenario, AnIndividualsResultCombinesItsScenarios) {
  EvalSettings s = sine_settings();
  const Genome g = random_genomes(s.genes, 1, 4)[0];
  const EvalResult one = evaluate(s, g);
  // One scenario is its own aggregate, bit for bit.
  const EvalResult same = aggregate_results(s.scenarios, std::vector<EvalResult>{one});
  EXPECT_EQ(bits(same.fitness), bits(one.fitness));
  EXPECT_EQ(bits(same.energy), bits(one.energy));

  EvalResult a = one, b = one;
  a.fitness = 0.4;
  a.max_tilt = 10;
  a.steps = 100;
  a.termination = Termination::kMaxTime;
  b.fitness = 0.2;
  b.max_tilt = 30;
  b.steps = 50;
  b.valid = false;
  b.termination = Termination::kBlowUp;
  b.distance = a.distance + 2;
  s.scenarios.aggregate = Aggregate::kMin;
  const EvalResult both = aggregate_results(s.scenarios, std::vector<EvalResult>{a, b});
  EXPECT_EQ(both.fitness, 0.2);
  EXPECT_EQ(both.steps, 150);
  EXPECT_EQ(both.max_tilt, 30);
  EXPECT_FALSE(both.valid);
  EXPECT_EQ(both.termination, Termination::kBlowUp);  // the scenario of lowest fitness
  EXPECT_DOUBLE_EQ(both.distance, a.distance + 1);
}

TEST(Fitness, EachKindScoresWhatItSays) {
  EvalSettings s = sine_settings();
  const Genome g = random_genomes(s.genes, 1, 6)[0];
  const EvalResult seed = evaluate(s, g);
  s.fitness.kind = FitnessKind::kDistance;
  const EvalResult distance = evaluate(s, g);
  EXPECT_EQ(bits(distance.fitness), bits(distance.distance));
  EXPECT_EQ(bits(distance.distance), bits(seed.distance));  // the episode is the same
  s.fitness.kind = FitnessKind::kSpeed;
  EXPECT_EQ(evaluate(s, g).fitness, seed.speed / s.walker.body_size[0]);
  s.fitness.kind = FitnessKind::kWeighted;
  s.fitness.distance_weight = 2;
  s.fitness.speed_weight = 3;
  s.fitness.cost_weight = 0.5;
  EXPECT_DOUBLE_EQ(evaluate(s, g).fitness, 2 * seed.distance +
                                               3 * seed.speed / s.walker.body_size[0] -
                                               0.5 * std::min(seed.cost_of_transport, 100.0));
  s.fitness.kind = FitnessKind::kCostOfTransport;
  s.fitness.min_speed = 1e3;  // out of reach: the score is the fraction of it
  EXPECT_DOUBLE_EQ(evaluate(s, g).fitness, std::max(0.0, seed.speed) / 1e3);
  s.fitness.min_speed = 1e-6;
  if (seed.speed >= 1e-6) {
    EXPECT_DOUBLE_EQ(evaluate(s, g).fitness, 1 + 1 / (1 + seed.cost_of_transport));
  }
}

// Only kind = seed ends an episode at the target: the other kinds are not capped.
TEST(Fitness, OnlyTheSeedKindStopsAtTheTarget) {
  EvalSettings s = sine_settings();
  s.sim.max_time = 3;
  s.fitness.target_distance = 1e-3;
  const Genome g = random_genomes(s.genes, 1, 8)[0];
  const EvalResult seed = evaluate(s, g);
  s.fitness.kind = FitnessKind::kDistance;
  const EvalResult distance = evaluate(s, g);
  EXPECT_EQ(distance.termination, Termination::kMaxTime);
  EXPECT_EQ(distance.steps, 720);
  // A walker that gets anywhere passes the seed kind's tiny target and stops there.
  ASSERT_GT(std::abs(distance.distance), 0.01);
  if (distance.distance > 0.01) {
    EXPECT_EQ(seed.termination, Termination::kTargetReached);
    EXPECT_LT(seed.steps, distance.steps);
  }
}

// The thesis' degenerate winner slid forward on two legs that never moved. With the gait gate
// such a walker scores next to nothing, while a walker whose feet all step keeps its score.
TEST(Fitness, TheGaitGateRefusesFrozenLegsAHighScore) {
  EvalSettings s = sine_settings();
  s.sim.max_time = 8;
  s.fitness.kind = FitnessKind::kDistance;
  // The best of 30 walkers whose hind legs never move (amplitudes of joints 4-7 at 0).
  Genome frozen;
  double best = -1;
  for (Genome g : random_genomes(s.genes, 30, 12)) {
    for (std::size_t j = 4; j < kJoints; ++j) g[3 * j] = 0;
    const double d = evaluate(s, g).fitness;
    if (d > best) {
      best = d;
      frozen = g;
    }
  }
  const EvalResult ungated = evaluate(s, frozen);
  ASSERT_GT(ungated.fitness, 0.3) << "no two-legged walker got anywhere";
  // Frozen hind legs only shake as they are dragged: a stride of a few degrees.
  EXPECT_LT(std::max(ungated.stride[2], ungated.stride[3]), 10.0);
  s.fitness.gate_stride = 20;
  const EvalResult gated = evaluate(s, frozen);
  EXPECT_EQ(gated.fitness, 0.0);
  EXPECT_EQ(bits(gated.distance), bits(ungated.distance));

  // Every leg striding further than the gate asks: the score is untouched.
  s.fitness.gate_stride = 0;
  const Genome walker = random_genomes(s.genes, 1, 13)[0];
  const EvalResult free = evaluate(s, walker);
  const double least = *std::min_element(free.stride.begin(), free.stride.end());
  ASSERT_GT(least, 5.0);
  s.fitness.gate_stride = least;
  EXPECT_EQ(bits(evaluate(s, walker).fitness), bits(free.fitness));
  // Below the gate, a negative score only gets worse.
  s.fitness.kind = FitnessKind::kWeighted;
  s.fitness.distance_weight = 0;
  s.fitness.speed_weight = 0;
  s.fitness.cost_weight = 1;
  s.fitness.gate_stride = 0;
  const double cost_only = evaluate(s, frozen).fitness;
  s.fitness.gate_stride = 20;
  EXPECT_LT(evaluate(s, frozen).fitness, cost_only);
}

TEST(JobTables, TerrainPerturbationAndScenariosAreReadCheckedAndResolved) {
  const Job job = parse_job(R"([terrain]
kind = "rough"
amplitude = 0.1
[perturbation]
push_impulse = 3.0
friction = [0.5, 1.5]
[scenarios]
count = 4
mode = "redrawn"
aggregate = "quantile"
quantile = 0.1
[fitness]
kind = "speed"
gate_stride = 20.0
)",
                            "t.toml");
  EXPECT_EQ(job.eval.terrain.kind, TerrainKind::kRough);
  EXPECT_EQ(job.eval.perturbation.friction, (std::array{0.5, 1.5}));
  EXPECT_EQ(job.eval.scenarios.count, 4);
  EXPECT_EQ(job.eval.scenarios.mode, ScenarioMode::kRedrawn);
  EXPECT_EQ(job.eval.fitness.kind, FitnessKind::kSpeed);
  // The resolved job reads back to the same one.
  const std::string resolved = resolved_toml(job);
  EXPECT_EQ(resolved_toml(parse_job(resolved, "r.toml")), resolved);
  EXPECT_NE(resolved.find("[scenarios]\ncount = 4"), std::string::npos);
  // A job that leaves the new tables alone resolves as it did before they existed.
  const std::string plain = resolved_toml(parse_job("", "p.toml"));
  for (const char* absent : {"[terrain]", "[perturbation]", "[scenarios]", "gate_stride"}) {
    EXPECT_EQ(plain.find(absent), std::string::npos) << absent;
  }

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[terrain]\nkind = \"hilly\"", "terrain.kind: expected one of 'flat', 'rough'"},
      {"[terrain]\nkind = \"steps\"\nstep_depth = 2.0\nstep_spacing = 1.0",
       "terrain.step_depth: must be smaller than terrain.step_spacing"},
      {"[terrain]\nkind = \"rough\"\nresolution = 0.01\nlength = 10000",
       "terrain.resolution: makes a grid of"},
      {"[perturbation]\nfriction = [1.5, 0.5]", "perturbation.friction: expected [low, high]"},
      {"[scenarios]\ncount = 0", "scenarios.count: expected an integer in [1, 10000]"},
      {"[scenarios]\naggregate = \"max\"", "scenarios.aggregate: expected one of"},
      {"[fitness]\nkind = \"fast\"", "fitness.kind: expected one of 'seed', 'distance'"},
  };
  expect_refused(bad);
}

TEST(JobTables, SensorNoiseAndDelayAreReadCheckedAndResolved) {
  const Job job = parse_job(R"([perturbation]
sensor_noise_joint_angles = 1.5
sensor_noise_foot_contacts = 0.1
sensor_delay = 6
)",
                            "n.toml");
  const PerturbationConfig& p = job.eval.perturbation;
  EXPECT_EQ(p.sensor_noise_joint_angles, 1.5);
  EXPECT_EQ(p.sensor_noise_foot_contacts, 0.1);
  EXPECT_EQ(p.sensor_delay, 6);
  EXPECT_FALSE(p.senses_exact());
  EXPECT_FALSE(p.none());
  const std::string resolved = resolved_toml(job);
  EXPECT_NE(resolved.find("sensor_delay = 6"), std::string::npos) << resolved;
  EXPECT_EQ(resolved_toml(parse_job(resolved, "r.toml")), resolved);
  // Zero noise and no delay, stated or not, resolve as before the keys existed: a perturbed job
  // of an older log keeps its text (and so its resume and replay).
  const std::string pushed = "[perturbation]\npush_impulse = 3.0\n";
  const std::string before = resolved_toml(parse_job(pushed, "p.toml"));
  EXPECT_EQ(before.find("sensor_"), std::string::npos) << before;
  EXPECT_EQ(
      resolved_toml(parse_job(pushed + "sensor_noise_height = 0.0\nsensor_delay = 0\n", "z.toml")),
      before);
  EXPECT_EQ(resolved_toml(parse_job("[perturbation]\nsensor_delay = 0\n", "z.toml")),
            resolved_toml(parse_job("", "e.toml")));

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[perturbation]\nsensor_delay = -1",
       "bad.toml:2:16: perturbation.sensor_delay: expected an integer in [0, 1000], got -1"},
      {"[perturbation]\nsensor_delay = 1.5", "perturbation.sensor_delay: expected an integer"},
      {"[perturbation]\nsensor_noise_foot_contacts = 0.7",
       "bad.toml:2:30: perturbation.sensor_noise_foot_contacts: expected a number in [0, 0.5]"},
      {"[perturbation]\nsensor_noise_joint_angles = -2.0",
       "perturbation.sensor_noise_joint_angles: expected a number in [0, 90]"},
      {"[perturbation]\nsensor_noise = 1.0", "perturbation.sensor_noise"},
  };
  expect_refused(bad);
}

TEST(JobTables, DamageIsReadCheckedAndResolved) {
  const Job job = parse_job(
      "[damage]\nkind = \"locked\"\nleg = \"hind_left\"\n"
      "joint = \"shoulder\"\nangle = -20.0\n",
      "d.toml");
  const DamageConfig& d = job.eval.damage;
  EXPECT_EQ(d.kind, DamageKind::kLocked);
  EXPECT_EQ(d.leg, DamagedLeg::kHindLeft);
  EXPECT_EQ(d.joint_index(), 4);
  EXPECT_EQ(d.angle, -20.0);
  const std::string resolved = resolved_toml(job);
  EXPECT_NE(resolved.find("[damage]\nkind = \"locked\"\nleg = \"hind_left\""), std::string::npos)
      << resolved;
  EXPECT_EQ(resolved_toml(parse_job(resolved, "r.toml")), resolved);
  // A whole walker's job resolves as it did before the table existed.
  EXPECT_EQ(resolved_toml(parse_job("[damage]\nkind = \"none\"\n", "n.toml")),
            resolved_toml(parse_job("", "e.toml")));

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[damage]\nkind = \"broken\"",
       "damage.kind: expected one of 'none', 'missing_lower', 'locked', 'weak', 'short'"},
      {"[damage]\nleg = \"middle\"", "damage.leg: expected one of 'front_left'"},
      {"[damage]\nkind = \"weak\"\nfraction = 1.5", "damage.fraction: expected a number in [0, 1]"},
      {"[damage]\nkind = \"locked\"\njoint = \"elbow\"\nangle = 30.0",
       "damage.angle: a locked elbow is held within its limits [-120, 10] deg, got 30"},
      {"[damage]\nkind = \"short\"\nfraction = 0.1",
       "damage.fraction: leaves a lower segment of 0.04 m, shorter than it is wide (0.06 m)"},
      {"[task]\nkind = \"sphere\"\n[damage]\nkind = \"weak\"",
       "damage.kind: a function task (task.kind = \"sphere\") has no walker to damage"},
      {"[damage]\nstrength = 0.5", "damage.strength"},
  };
  expect_refused(bad);
}

}  // namespace
}  // namespace evowalk
