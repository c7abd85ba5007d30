#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <string_view>

#include "controller.hpp"
#include "controllers.hpp"
#include "episode.hpp"
#include "sensors.hpp"
#include "terrain.hpp"

namespace evowalk {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Genome seed_genome_with_order(std::array<int, 4> order, double leg_time) {
  Genome g = seed_default_genome();
  g[seed_gene::kLegTime] = leg_time;
  for (int i = 0; i < 4; ++i)
    g[static_cast<std::size_t>(seed_gene::kLegOrder + i)] = order[static_cast<std::size_t>(i)];
  return g;
}

// Records the active leg, the phase of every leg and the drives after each step.
class Recorder final : public StepObserver {
 public:
  void on_step(const StepView& view) override {
    time.push_back(view.time);
    active.push_back(view.controller.active_leg());
    std::array<LegPhase, kLegs> p{};
    for (int l = 0; l < kLegs; ++l) p[static_cast<std::size_t>(l)] = view.controller.phase(l);
    phases.push_back(p);
    angles.push_back(view.angles);
    drives.push_back(view.drives);
  }
  std::vector<double> time;
  std::vector<int> active;
  std::vector<std::array<LegPhase, kLegs>> phases;
  std::vector<std::array<double, kJoints>> angles;
  std::vector<std::array<JointDrive, kJoints>> drives;
};

TEST(SeedController, LegOrderIsHonouredOverTime) {
  EvalSettings s = default_settings();
  s.sim.max_time = 10;
  s.sim.progress_window = 0;
  const std::array<int, 4> order = {2, 0, 3, 1};
  const double leg_time = 0.5;
  Recorder rec;
  evaluate(s, seed_genome_with_order(order, leg_time), &rec);
  ASSERT_EQ(rec.time.size(), 2401u);
  // After step n the controller has run for the step that started at (n - 1) dt.
  for (std::size_t n = 1; n < rec.time.size(); ++n) {
    const double t = static_cast<double>(n - 1) * s.sim.timestep;
    const auto turn = static_cast<std::size_t>(std::floor(t / leg_time)) % 4;
    ASSERT_EQ(rec.active[n], order[turn]) << "at t = " << t;
  }
}

TEST(SeedController, OnlyTheActiveLegLeavesTheRestPose) {
  EvalSettings s = default_settings();
  s.sim.max_time = 10;
  s.sim.progress_window = 0;
  Recorder rec;
  evaluate(s, seed_genome_with_order({1, 3, 0, 2}, 0.8), &rec);
  for (std::size_t n = 1; n < rec.time.size(); ++n) {
    for (int l = 0; l < kLegs; ++l) {
      if (l != rec.active[n]) {
        EXPECT_EQ(rec.phases[n][static_cast<std::size_t>(l)], LegPhase::kRest);
      }
    }
  }
}

// Driven with synthetic angles: the elbow stays bent until the shoulder reaches the front.
TEST(SeedController, ElbowWaitsForTheShoulder) {
  ControllerConfig config;
  const Genome g = seed_genome_with_order({0, 1, 2, 3}, 1.2);
  auto c = make_controller(config, WalkerSpec{}, g);
  const double front = g[seed_gene::kShoulderFront] * kDeg;
  const double back = g[seed_gene::kShoulderBack] * kDeg;
  const double bent = g[seed_gene::kElbowFront] * kDeg;
  const double straight = g[seed_gene::kElbowBack] * kDeg;
  std::array<double, kJoints> angles{};
  std::array<JointDrive, kJoints> drives{};

  c->update({0.0, angles}, drives);
  EXPECT_EQ(c->phase(0), LegPhase::kLift);
  EXPECT_DOUBLE_EQ(drives[0].target, back);
  EXPECT_DOUBLE_EQ(drives[1].target, bent);

  angles[0] = back;  // shoulder reached the back position: swing forward, elbow still bent
  c->update({0.1, angles}, drives);
  EXPECT_EQ(c->phase(0), LegPhase::kSwing);
  EXPECT_DOUBLE_EQ(drives[0].target, front);
  EXPECT_DOUBLE_EQ(drives[1].target, bent);

  // However long the shoulder lags, and wherever the elbow is, the elbow keeps waiting.
  angles[0] = front + 10 * kDeg;
  angles[1] = straight;
  for (double t = 0.2; t < 1.0; t += 0.1) {
    c->update({t, angles}, drives);
    EXPECT_EQ(c->phase(0), LegPhase::kSwing);
    EXPECT_DOUBLE_EQ(drives[1].target, bent);
  }

  angles[0] = front + 2 * kDeg;  // within the 5 degree tolerance
  c->update({1.0, angles}, drives);
  EXPECT_EQ(c->phase(0), LegPhase::kStraighten);
  EXPECT_DOUBLE_EQ(drives[0].target, front);
  EXPECT_DOUBLE_EQ(drives[1].target, straight);

  c->update({1.05, angles}, drives);  // elbow already straight: pull back to the middle
  EXPECT_EQ(c->phase(0), LegPhase::kPullBack);
  EXPECT_DOUBLE_EQ(drives[0].target, g[seed_gene::kShoulderMiddle] * kDeg);

  angles[0] = g[seed_gene::kShoulderMiddle] * kDeg;
  c->update({1.1, angles}, drives);
  EXPECT_EQ(c->phase(0), LegPhase::kRest);

  c->update({1.2, angles}, drives);  // the next leg's turn
  EXPECT_EQ(c->active_leg(), 1);
  EXPECT_EQ(c->phase(1), LegPhase::kLift);
}

// In real episodes the phases follow lift, swing, straighten, pull back, rest, and the elbow
// straightens only once the shoulder was within tolerance of the front position.
TEST(SeedController, PhasesFollowTheStrokeInPhysics) {
  EvalSettings s = default_settings();
  s.sim.max_time = 20;
  s.sim.progress_window = 0;
  Genome g = seed_genome_with_order({0, 1, 2, 3}, 1.5);
  g[seed_gene::kShoulderDamper] = 10;
  g[seed_gene::kElbowDamper] = 5;
  Recorder rec;
  evaluate(s, g, &rec);
  const double front = g[seed_gene::kShoulderFront] * kDeg;
  const double tolerance = s.controller.reach_tolerance * kDeg;
  int straightened = 0;
  for (std::size_t n = 2; n < rec.time.size(); ++n) {
    for (int l = 0; l < kLegs; ++l) {
      const auto ul = static_cast<std::size_t>(l);
      const LegPhase before = rec.phases[n - 1][ul];
      const LegPhase now = rec.phases[n][ul];
      if (before == now) continue;
      const bool new_turn = now == LegPhase::kLift;
      const bool to_rest = now == LegPhase::kRest;  // the stroke ended, or the turn did
      const bool next = static_cast<int>(now) == static_cast<int>(before) + 1;
      EXPECT_TRUE(new_turn || to_rest || next) << "leg " << l << " at step " << n;
      if (now == LegPhase::kStraighten) {
        ++straightened;
        EXPECT_LE(std::abs(rec.angles[n - 1][2 * ul] - front), tolerance + 1e-12);
      }
      if (before == LegPhase::kSwing || before == LegPhase::kLift) {
        EXPECT_DOUBLE_EQ(rec.drives[n - 1][2 * ul + 1].target, g[seed_gene::kElbowFront] * kDeg);
      }
    }
  }
  EXPECT_GT(straightened, 4);  // the stroke really ran, several times
}

TEST(SineController, TargetsFollowTheOscillators) {
  ControllerConfig config;
  config.kind = ControllerKind::kSine;
  const GeneSpec spec = gene_spec(config, WalkerSpec{});
  ASSERT_EQ(spec.size(), 3 * kJoints + 1);
  RandomStream stream(3, 0, 0, 0, Purpose::kTest);
  const Genome g = random_genome(spec, stream);
  auto c = make_controller(config, WalkerSpec{}, g);
  std::array<double, kJoints> angles{};
  std::array<JointDrive, kJoints> drives{};
  const double f = g[3 * kJoints];
  for (double t : {0.0, 0.3, 1.7}) {
    c->update({t, angles}, drives);
    for (std::size_t j = 0; j < kJoints; ++j) {
      const double expected =
          g[3 * j + 1] * kDeg +
          g[3 * j] * kDeg * std::sin(2 * std::numbers::pi * f * t + g[3 * j + 2] * kDeg);
      EXPECT_NEAR(drives[j].target, expected, 1e-12);
      EXPECT_EQ(drives[j].spring, config.sine_spring);
      EXPECT_EQ(drives[j].damper, config.sine_damper);
    }
  }
  EXPECT_EQ(c->active_leg(), -1);
}

TEST(GeneSpec, SeedGenesAreTheSeedsFourteenInOrder) {
  const GeneSpec spec = gene_spec(ControllerConfig{}, WalkerSpec{});
  ASSERT_EQ(spec.size(), 14);
  EXPECT_EQ(spec.genes[0].name, "shoulder_spring");
  EXPECT_EQ(spec.genes[4].name, "shoulder_middle");
  EXPECT_EQ(spec.genes[9].name, "leg_time");
  ASSERT_EQ(spec.blocks.size(), 1u);
  EXPECT_EQ(spec.blocks[0].first, 10);
  EXPECT_EQ(spec.blocks[0].size, 4);
  // The seed's test-UI defaults lie within the default ranges.
  EXPECT_NO_THROW(validate_genome(seed_default_genome(), spec, "defaults"));
}

TEST(GeneSpec, RangeOverridesApply) {
  ControllerConfig config;
  config.ranges["leg_time"] = {0.5, 0.6};
  const GeneSpec spec = gene_spec(config, WalkerSpec{});
  EXPECT_EQ(spec.genes[seed_gene::kLegTime].lower, 0.5);
  EXPECT_EQ(spec.genes[seed_gene::kLegTime].upper, 0.6);
}

TEST(ControllerRegistry, EveryKindDeclaresItsNameGenesAndSensors) {
  ASSERT_EQ(kControllerKindNames.size(), kControllers.size());
  for (const ControllerType& type : kControllers) {
    EXPECT_STREQ(controller_kind_name(type.value), type.name);
    EXPECT_EQ(&controller_type(type.value), &type);
    // Every kind reads the clock or the joint angles at least; the gene spec is the kind's own.
    EXPECT_TRUE(type.reads.has(Sensor::kClock) || type.reads.has(Sensor::kJointAngles));
    ControllerConfig config;
    config.kind = type.value;
    AdmissibleRanges admissible;
    const GeneSpec genes = default_gene_spec(config, WalkerSpec{}, &admissible);
    ASSERT_EQ(admissible.size(), genes.genes.size()) << type.name;
    Genome middle;
    for (int k = 0; k < genes.size(); ++k) {
      const PermutationBlock* block = genes.block_of(k);
      const Gene& gene = genes.genes[k];
      middle.push_back(block != nullptr ? k - block->first : (gene.lower + gene.upper) / 2);
    }
    EXPECT_NE(make_controller(config, WalkerSpec{}, middle), nullptr) << type.name;
  }
  EXPECT_EQ(controller_type(ControllerKind::kSeed).reads,
            (SensorSet{Sensor::kClock, Sensor::kJointAngles}));
  EXPECT_EQ(controller_type(ControllerKind::kSine).reads, SensorSet{Sensor::kClock});
}

TEST(Sensors, AControllerIsGivenWhatItReadsAndNothingElse) {
  WalkerWorld world(WalkerSpec{});
  for (int k = 0; k < 240; ++k) world.step(1.0 / 240.0);
  Senses none;
  read_senses(world, SensorSet{Sensor::kClock, Sensor::kJointAngles}, none);
  EXPECT_EQ(none.velocities, (std::array<double, kJoints>{}));
  EXPECT_EQ(none.feet, (std::array<bool, kLegs>{}));
  EXPECT_EQ(none.tilt, 0.0);
  Senses all;
  read_senses(world, SensorSet{Sensor::kJointVelocities, Sensor::kFootContacts, Sensor::kBodyTilt},
              all);
  for (int j = 0; j < kJoints; ++j) EXPECT_EQ(all.velocities[j], world.joint_velocity(j));
  EXPECT_EQ(all.feet, world.feet_on_ground());
  // A second after the drop onto the ground: some foot down, the tilt a real angle.
  EXPECT_NE(all.feet, (std::array<bool, kLegs>{}));
  EXPECT_GE(all.tilt, 0.0);
  EXPECT_LE(all.tilt, 180.0);
}

// Standing still a second after the drop, the senses are what physics says they must be: the
// ground carries the walker's weight through its feet, gravity points down the body's own y
// axis about as much as the body is level, the body barely turns, and it stands at its height.
TEST(Sensors, AStandingWalkerSensesItsWeightGravityAndHeight) {
  const WalkerSpec spec;
  const ControllerConfig controller;
  const JointDrive hold{0, controller.sine_spring, controller.sine_damper};
  const auto stand = [&](WalkerWorld& w) {
    for (int k = 0; k < 480; ++k) {
      for (int j = 0; j < kJoints; ++j) w.set_drive(j, hold, 1.0 / 240.0);
      w.step(1.0 / 240.0);
    }
  };
  WalkerWorld world(spec);
  stand(world);
  Senses s;
  read_senses(world,
              SensorSet{Sensor::kFootForces, Sensor::kGravity, Sensor::kAngularVelocity,
                        Sensor::kHeight, Sensor::kBodyTilt},
              s);
  double mass =
      spec.body_mass + spec.head_mass + kLegs * (spec.upper_leg_mass + spec.lower_leg_mass);
  double carried = 0;
  for (double f : s.foot_forces) carried += f;
  EXPECT_NEAR(carried, mass * 9.81, 0.1 * mass * 9.81);
  const double norm = std::hypot(s.gravity[0], s.gravity[1], s.gravity[2]);
  EXPECT_NEAR(norm, 1.0, 1e-12);
  EXPECT_NEAR(std::acos(-s.gravity[1]) * 180 / std::numbers::pi, s.tilt, 1e-6);
  for (double w : s.angular_velocity) EXPECT_LT(std::abs(w), 0.05);
  EXPECT_NEAR(s.height, world.position(0)[1], 1e-9);  // the plane y = 0 under it
  // On a step the ground under the body is higher, and so the height smaller.
  TerrainConfig up;
  up.kind = TerrainKind::kSteps;
  up.start = -1;
  up.step_depth = 0.5;
  up.step_spacing = 0.6;
  up.step_height = 0.05;
  const Terrain steps = make_terrain(up, 1);
  WalkerWorld on_steps(spec, {}, DriveMode::kSpringDamper, &steps);
  stand(on_steps);
  EXPECT_LT(on_steps.height_above_ground(), on_steps.position(0)[1]);
}

// The flat vector a controller reads has 33 values in the documented order, each named.
TEST(Sensors, TheSensorVectorFollowsItsNamedOrder) {
  Senses s;
  for (int j = 0; j < kJoints; ++j) s.angles[j] = j, s.velocities[j] = 10 + j;
  s.feet = {true, false, true, false};
  s.foot_forces = {1, 2, 3, 4};
  s.gravity = {0.1, -0.9, 0.2};
  s.angular_velocity = {5, 6, 7};
  s.height = 0.3;
  s.time = 0.25;
  const auto v = sensor_values(s, 1.0);  // a quarter of a cycle: sin 1, cos 0
  const auto& names = sensor_names();
  const auto at = [&](std::string_view name) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (name == names[k]) return v[k];
    }
    ADD_FAILURE() << "no sensor " << name;
    return 0.0;
  };
  EXPECT_EQ(at("joint_angle.front_left_shoulder"), 0);
  EXPECT_EQ(at("joint_velocity.hind_right_elbow"), 17);
  EXPECT_EQ(at("foot_contact.front_left"), 1);
  EXPECT_EQ(at("foot_contact.front_right"), 0);
  EXPECT_EQ(at("foot_force.hind_right"), 4);
  EXPECT_EQ(at("gravity.y"), -0.9);
  EXPECT_EQ(at("angular_velocity.z"), 7);
  EXPECT_EQ(at("height"), 0.3);
  EXPECT_NEAR(at("phase.sin"), 1, 1e-15);
  EXPECT_NEAR(at("phase.cos"), 0, 1e-15);
  std::set<std::string> distinct(names.begin(), names.end());
  EXPECT_EQ(distinct.size(), names.size());
}

// The linear policy on the joint angles alone: each target is the middle of the joint's limits
// plus half their span times tanh(w . angles / sqrt(8) + b), in single precision.
TEST(NetworkController, TheLinearPolicyIsTanhOfTheScaledWeightedSum) {
  ControllerConfig config;
  config.kind = ControllerKind::kLinear;
  config.inputs = {Sensor::kJointAngles};
  const WalkerSpec walker;
  const GeneSpec spec = gene_spec(config, walker);
  ASSERT_EQ(spec.size(), kJoints * (kJoints + 1));  // no clock: no frequency gene
  EXPECT_EQ(spec.genes[0].name, "l1.front_left_shoulder.w.joint_angle.front_left_shoulder");
  EXPECT_EQ(spec.genes[kJoints].name, "l1.front_left_shoulder.b");
  RandomStream stream(5, 0, 0, 0, Purpose::kTest);
  const Genome g = random_genome(spec, stream);
  auto c = make_controller(config, walker, g);
  Senses senses;
  for (int j = 0; j < kJoints; ++j) senses.angles[j] = 0.1 * j - 0.3;
  std::array<JointDrive, kJoints> drives{};
  c->update(senses, drives);
  for (int j = 0; j < kJoints; ++j) {
    double sum = g[j * (kJoints + 1) + kJoints];
    for (int i = 0; i < kJoints; ++i) {
      sum += g[j * (kJoints + 1) + i] * senses.angles[i] / std::sqrt(8.0);
    }
    const auto limits = walker.joint_limits_rad(j);
    const double expected =
        (limits[0] + limits[1]) / 2 + (limits[1] - limits[0]) / 2 * std::tanh(sum);
    EXPECT_NEAR(drives[j].target, expected, 1e-5) << j;
    EXPECT_EQ(drives[j].spring, config.sine_spring);
    EXPECT_EQ(drives[j].damper, config.sine_damper);
  }
}

// A 2 x 64 network on all 33 sensor values has its genes layer by layer, unit by unit, each
// unit's weights then its bias, and the phase clock's frequency last.
TEST(NetworkController, MlpGenesAreNamedLayerByLayer) {
  ControllerConfig config;
  config.kind = ControllerKind::kMlp;
  const GeneSpec spec = gene_spec(config, WalkerSpec{});
  const int first = 64 * (kSensorValues + 1);
  const int second = first + 64 * 65;
  ASSERT_EQ(spec.size(), second + kJoints * 65 + 1);
  EXPECT_EQ(spec.genes[0].name, "l1.h0.w.joint_angle.front_left_shoulder");
  EXPECT_EQ(spec.genes[kSensorValues - 1].name, "l1.h0.w.phase.cos");
  EXPECT_EQ(spec.genes[kSensorValues].name, "l1.h0.b");
  EXPECT_EQ(spec.genes[first].name, "l2.h0.w.h0");
  EXPECT_EQ(spec.genes[second].name, "l3.front_left_shoulder.w.h0");
  EXPECT_EQ(spec.genes[spec.size() - 2].name, "l3.hind_right_elbow.b");
  EXPECT_EQ(spec.genes.back().name, "frequency");
  EXPECT_EQ(spec.genes[0].lower, -1);
  EXPECT_EQ(spec.genes[0].upper, 1);
  // It reads every sensor of its inputs; a linear policy on fewer reads fewer.
  const SensorSet reads = controller_reads(config);
  for (Sensor s : kPolicyInputs) EXPECT_TRUE(reads.has(s));
  config.kind = ControllerKind::kLinear;
  config.inputs = {Sensor::kGravity};
  EXPECT_FALSE(controller_reads(config).has(Sensor::kHeight));
  EXPECT_TRUE(controller_reads(config).has(Sensor::kGravity));
  EXPECT_EQ(gene_spec(config, WalkerSpec{}).size(), kJoints * 4);
}

// A closed-loop walker reads its sensors: two evaluations give the same bits, and a change to
// one weight on gravity alone changes the gait.
TEST(NetworkController, AClosedLoopWalkerReplaysAndReactsToItsSensors) {
  EvalSettings s;
  s.controller.kind = ControllerKind::kMlp;
  s.controller.hidden = {16};
  s.sim.max_time = 3;
  s.genes = gene_spec(s.controller, s.walker);
  RandomStream stream(9, 0, 0, 0, Purpose::kTest);
  Genome g = random_genome(s.genes, stream);
  const EvalResult a = evaluate(s, g);
  const EvalResult b = evaluate(s, g);
  EXPECT_EQ(a.fitness, b.fitness);
  EXPECT_EQ(a.distance, b.distance);
  EXPECT_GT(a.steps, 0);
  const int gravity = s.genes.find("l1.h0.w.gravity.y");
  ASSERT_GE(gravity, 0);
  g[gravity] = g[gravity] > 0 ? -1 : 1;
  EXPECT_NE(evaluate(s, g).distance, a.distance);
}

// Without coupling or feedback each leg's phase runs at 2 pi f from its lag, and the targets
// follow it; feedback slows a leg whose loaded foot is about to lift.
TEST(CpgController, PhasesRunFromTheirLagsAndYieldToTheLoad) {
  ControllerConfig config;
  config.kind = ControllerKind::kCpg;
  const WalkerSpec walker;
  const GeneSpec spec = gene_spec(config, walker);
  ASSERT_EQ(spec.size(), 22);
  Genome g(spec.genes.size());
  for (int k = 0; k < spec.size(); ++k) g[k] = (spec.genes[k].lower + spec.genes[k].upper) / 2;
  const auto set = [&](std::string_view name, double v) { g[spec.find(name)] = v; };
  set("frequency", 1.0);
  set("coupling", 0);
  set("feedback", 0);
  set("front_right_lag", 90);
  auto c = make_controller(config, walker, g);
  std::array<JointDrive, kJoints> drives{};
  Senses senses;
  const double dt = 1.0 / 240;
  for (int step = 0; step <= 60; ++step) {
    senses.time = step * dt;
    c->update(senses, drives);
  }
  const double phase = 2 * std::numbers::pi * 60 * dt;  // a quarter cycle
  const auto target = [&](int joint, double phi) {
    const double amplitude = g[3 + 2 * joint] * kDeg;
    const double offset = g[3 + 2 * joint + 1] * kDeg;
    return joint % 2 == 0 ? offset + amplitude * std::cos(phi)
                          : offset - amplitude * std::max(0.0, std::sin(phi));
  };
  EXPECT_NEAR(drives[0].target, target(0, phase), 1e-9);
  EXPECT_NEAR(drives[1].target, target(1, phase), 1e-9);
  EXPECT_NEAR(drives[2].target, target(2, phase + std::numbers::pi / 2), 1e-9);
  EXPECT_NEAR(drives[3].target, target(3, phase + std::numbers::pi / 2), 1e-9);

  // Loaded at phase 0 (about to lift), the front left leg with feedback falls behind.
  set("feedback", 5.0);
  auto fed = make_controller(config, walker, g);
  Senses loaded;
  loaded.foot_forces = {40, 0, 0, 0};
  std::array<JointDrive, kJoints> held{};
  for (int step = 0; step <= 10; ++step) {
    loaded.time = step * dt;
    fed->update(loaded, held);
  }
  // The shoulder target is offset + amplitude cos(phi): behind in phase, it is still further back.
  const double unfed = target(0, 2 * std::numbers::pi * 10 * dt);
  EXPECT_GT(held[0].target, unfed);
}

}  // namespace
}  // namespace evowalk
