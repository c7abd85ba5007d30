#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "test_support.hpp"
#include "trajectory.hpp"

namespace evowalk {
namespace {

using testing::bits;

// Every field of two results, compared as bits.
void expect_same_bits(const EvalResult& a, const EvalResult& b) {
  EXPECT_EQ(bits(a.fitness), bits(b.fitness));
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.termination, b.termination);
  EXPECT_EQ(bits(a.distance), bits(b.distance));
  EXPECT_EQ(bits(a.speed), bits(b.speed));
  EXPECT_EQ(bits(a.sim_time), bits(b.sim_time));
  EXPECT_EQ(a.steps, b.steps);
  for (std::size_t l = 0; l < kLegs; ++l) {
    EXPECT_EQ(bits(a.leg_activity[l]), bits(b.leg_activity[l]));
  }
  EXPECT_EQ(bits(a.mean_height), bits(b.mean_height));
  EXPECT_EQ(bits(a.min_height), bits(b.min_height));
  EXPECT_EQ(bits(a.mean_tilt), bits(b.mean_tilt));
  EXPECT_EQ(bits(a.max_tilt), bits(b.max_tilt));
  EXPECT_EQ(bits(a.energy), bits(b.energy));
  EXPECT_EQ(bits(a.cost_of_transport), bits(b.cost_of_transport));
  EXPECT_EQ(bits(a.max_limit_excess), bits(b.max_limit_excess));
}

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

using testing::random_genomes;

// A sine genome with every amplitude 0: the walker just stands.
Genome standing_sine_genome(const GeneSpec& spec) {
  Genome g(static_cast<std::size_t>(spec.size()), 0.0);
  g.back() = 1.0;
  for (std::size_t j = 0; j < kJoints; ++j) g[3 * j + 1] = j % 2 == 0 ? 0.0 : -1.0;
  return g;
}

TEST(Episode, SameGenomeTwiceGivesTheSameBitsAndTrajectory) {
  EvalSettings s = default_settings();
  s.sim.max_time = 15;
  const Genome g = random_genomes(s.genes, 1, 42)[0];
  TrajectoryRecorder first(1), second(1);
  const EvalResult a = evaluate(s, g, &first);
  const EvalResult b = evaluate(s, g, &second);
  expect_same_bits(a, b);
  EXPECT_EQ(first.frames(), a.steps + 1);
  EXPECT_TRUE(same_bytes(first.position(), second.position()));
  EXPECT_TRUE(same_bytes(first.orientation(), second.orientation()));
  EXPECT_TRUE(same_bytes(first.joint_angle(), second.joint_angle()));
  EXPECT_TRUE(same_bytes(first.joint_torque(), second.joint_torque()));
  // Observing an episode does not change it.
  expect_same_bits(a, evaluate(s, g));
}

TEST(Episode, ResultsDoNotDependOnThreadsOrOrder) {
  for (ControllerKind kind : {ControllerKind::kSeed, ControllerKind::kSine}) {
    EvalSettings s = default_settings();
    s.controller.kind = kind;
    s.genes = gene_spec(s.controller, s.walker);
    s.sim.max_time = 12;
    const auto genomes = random_genomes(s.genes, 64, 7);
    const auto one = evaluate_batch(s, genomes, 1);
    // The same genomes in a shuffled order, on two threads.
    std::vector<std::size_t> order(genomes.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = (k * 37 + 11) % order.size();
    std::vector<Genome> shuffled;
    for (std::size_t k : order) shuffled.push_back(genomes[k]);
    const auto two = evaluate_batch(s, shuffled, 2);
    for (std::size_t k = 0; k < order.size(); ++k) {
      SCOPED_TRACE(k);
      expect_same_bits(one[order[k]], two[k]);
    }
  }
}

TEST(Episode, ProgressRuleStopsAStandingWalkerAtFiveSeconds) {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kSine;
  s.genes = gene_spec(s.controller, s.walker);
  const EvalResult r = evaluate(s, standing_sine_genome(s.genes));
  EXPECT_EQ(r.termination, Termination::kNoProgress);
  EXPECT_EQ(r.steps, 1200);
  EXPECT_DOUBLE_EQ(r.sim_time, 5.0);
  EXPECT_LT(std::abs(r.distance), 0.2);
  EXPECT_TRUE(r.valid);
}

TEST(Episode, MaxTimeEndsAnEpisodeWithoutProgressRule) {
  EvalSettings s = default_settings();
  s.sim.progress_window = 0;
  s.sim.max_time = 2;
  const EvalResult r = evaluate(s, seed_default_genome());
  EXPECT_EQ(r.termination, Termination::kMaxTime);
  EXPECT_EQ(r.steps, 480);
}

TEST(Episode, FitnessIsTheSeedFormula) {
  EvalSettings s = default_settings();
  s.sim.max_time = 30;
  for (const EvalResult& r : evaluate_batch(s, random_genomes(s.genes, 32, 3), 2)) {
    const double d = std::clamp(r.distance, 0.0, 50.0);
    const double v = std::clamp(r.speed, 0.0, 0.3);
    EXPECT_DOUBLE_EQ(r.fitness, 0.85 * d / 50 + 0.15 * v / 0.3);
    EXPECT_DOUBLE_EQ(r.speed, r.distance / r.sim_time);
    EXPECT_GE(r.fitness, 0.0);
    EXPECT_LE(r.fitness, 1.0);
  }
}

TEST(Episode, ReachingTheTargetEndsTheEpisodeWithFullDistanceScore) {
  EvalSettings s = default_settings();
  s.sim.max_time = 30;
  const auto genomes = random_genomes(s.genes, 64, 9);
  const auto results = evaluate_batch(s, genomes, 2);
  const auto best = std::max_element(results.begin(), results.end(),
                                     [](auto& a, auto& b) { return a.distance < b.distance; });
  ASSERT_GT(best->distance, 1.0) << "no random genome walked a metre";
  const Genome& walker = genomes[static_cast<std::size_t>(best - results.begin())];
  s.fitness.target_distance = 0.5;
  const EvalResult r = evaluate(s, walker);
  EXPECT_EQ(r.termination, Termination::kTargetReached);
  EXPECT_GE(r.distance, 0.5);
  EXPECT_LT(r.steps, best->steps);
  EXPECT_DOUBLE_EQ(r.fitness, 0.85 + 0.15 * std::min(r.speed, 0.3) / 0.3);
}

TEST(Episode, MetricsDescribeTheGait) {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kSine;
  s.genes = gene_spec(s.controller, s.walker);
  s.sim.progress_window = 0;
  s.sim.max_time = 5;
  const EvalResult still = evaluate(s, standing_sine_genome(s.genes));
  // A standing walker: no leg moves, the body stays up and level, and no distance is covered.
  for (double a : still.leg_activity) EXPECT_LT(a, 0.05);
  EXPECT_GT(still.min_height, 0.7);
  EXPECT_LT(still.max_tilt, 2.0);
  EXPECT_LT(std::abs(still.distance), 0.05);

  // Only the front-left leg oscillates: only its activity is large.
  Genome one_leg = standing_sine_genome(s.genes);
  one_leg[0] = 30;  // front_left_shoulder amplitude
  one_leg[3] = 40;  // front_left_elbow amplitude
  const EvalResult r = evaluate(s, one_leg);
  EXPECT_GT(r.leg_activity[0], 1.0);
  for (std::size_t l = 1; l < kLegs; ++l) EXPECT_LT(r.leg_activity[l], 0.5 * r.leg_activity[0]);
  EXPECT_GT(r.energy, still.energy);
}

// Sensor noise and delay ([perturbation] sensor_noise_*, sensor_delay).

// A seed-controller walker (evolved by jobs/quickstart.toml with 10 s episodes in 12
// generations): about 5.5 m in 8 s.
const Genome kWalker = {509.1676946424159,
                        68.45023774933439,
                        -56.610056596439534,
                        6.073989431184776,
                        16.8319397918251,
                        938.2540924976673,
                        31.863531323304933,
                        -92.68647257402631,
                        -4.133502042473285,
                        0.31648089568714394,
                        1,
                        2,
                        0,
                        3};

// The default settings (the seed controller) with 8 s episodes and noise on the joint angles.
EvalSettings noisy_settings(double angle_noise) {
  EvalSettings s = default_settings();
  s.sim.max_time = 8;
  s.perturbation.sensor_noise_joint_angles = angle_noise;
  return s;
}

// Every sensor of two senses compared as bits (the clock apart).
bool same_senses(const Senses& a, const Senses& b) {
  const auto va = sensor_values(a, 1.0), vb = sensor_values(b, 1.0);
  // The last two values are the phase, that is the clock.
  for (std::size_t k = 0; k + 2 < va.size(); ++k) {
    if (bits(va[k]) != bits(vb[k])) return false;
  }
  return bits(a.tilt) == bits(b.tilt);
}

TEST(SensorNoise, ChangesTheEpisodeAndReplaysBitForBitOnAnyThreads) {
  const Genome& g = kWalker;
  const EvalResult clean = evaluate(noisy_settings(0), g);
  const EvalSettings s = noisy_settings(2);
  const EvalResult a = evaluate(s, g);
  const EvalResult b = evaluate(s, g);
  expect_same_bits(a, b);
  EXPECT_NE(bits(a.energy), bits(clean.energy));
  // The seed controller still walks on noisy angles.
  EXPECT_GT(clean.distance, 4);
  EXPECT_GT(a.distance, 0.8 * clean.distance);
  // Observing the episode, which measures every sensor, changes nothing of it.
  TrajectoryRecorder recorder(1);
  expect_same_bits(a, evaluate(s, g, &recorder));
  // Many genomes, on one thread and on three in another order.
  const auto genomes = random_genomes(s.genes, 12, 5);
  const auto one = evaluate_batch(s, genomes, 1);
  std::vector<Genome> reversed(genomes.rbegin(), genomes.rend());
  const auto three = evaluate_batch(s, reversed, 3);
  for (std::size_t k = 0; k < genomes.size(); ++k) {
    SCOPED_TRACE(k);
    expect_same_bits(one[k], three[genomes.size() - 1 - k]);
  }
  // Another scenario draws other noise.
  EXPECT_NE(bits(evaluate(s, g, scenario_of(s, 1, 0, 0)).energy), bits(a.energy));
}

TEST(SensorNoise, ZeroNoiseAndDelayAreTheBitsOfNoPerturbation) {
  const Genome& g = kWalker;
  EvalSettings s = noisy_settings(0);
  TrajectoryRecorder exact(1);
  const EvalResult plain = evaluate(s, g, &exact);
  // What the controller sees is what is measured, frame by frame.
  ASSERT_EQ(exact.frames(), plain.steps + 1);
  for (std::int64_t f = 0; f < exact.frames(); ++f) {
    ASSERT_TRUE(same_senses(exact.seen()[f], exact.measured()[f])) << f;
  }
  // Noise on sensors the seed controller does not read changes nothing of its episode.
  s.perturbation.sensor_noise_joint_velocities = 50;
  s.perturbation.sensor_noise_gravity = 0.1;
  s.perturbation.sensor_noise_foot_contacts = 0.3;
  expect_same_bits(plain, evaluate(s, g));
}

TEST(SensorNoise, IsDrawnPerSensorAndStepWithTheStatedSpread) {
  PerturbationConfig p;
  p.sensor_noise_joint_angles = 2;      // deg
  p.sensor_noise_foot_forces = 3;       // N
  p.sensor_noise_foot_contacts = 0.25;  // probability of a wrong reading
  p.sensor_noise_height = 0.01;         // m
  const SensorSet measures = {Sensor::kClock, Sensor::kJointAngles, Sensor::kFootContacts,
                              Sensor::kFootForces};
  SenseChannel channel(p, 77);
  Senses truth;
  truth.angles.fill(0.5);
  truth.foot_forces.fill(10);
  double sum = 0, squares = 0, forces = 0, flips = 0;
  constexpr int kSteps = 4000;
  for (int t = 0; t < kSteps; ++t) {
    truth.time = t / 240.0;
    const Senses& seen = channel.pass(truth, t, measures);
    EXPECT_EQ(bits(seen.time), bits(truth.time));
    // A sensor not measured stays as it was given, noise or not.
    EXPECT_EQ(seen.height, 0.0);
    for (double a : seen.angles) {
      sum += a - 0.5;
      squares += (a - 0.5) * (a - 0.5);
    }
    for (double f : seen.foot_forces) forces += (f - 10) * (f - 10);
    for (bool down : seen.feet) flips += down ? 1 : 0;
  }
  const double n = kSteps * kJoints;
  const double deg = std::numbers::pi / 180;
  EXPECT_NEAR(sum / n, 0, 5 * 2 * deg / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(squares / n), 2 * deg, 0.03 * 2 * deg);
  EXPECT_NEAR(std::sqrt(forces / (kSteps * kLegs)), 3, 0.1);
  EXPECT_NEAR(flips / (kSteps * kLegs), 0.25, 0.02);

  // The same seed, the same noise; each sensor's noise its own: adding velocity noise leaves
  // that of the angles as it was.
  p.sensor_noise_joint_velocities = 10;
  SenseChannel again(p, 77), other(p, 78);
  truth.time = 0;
  const Senses a = again.pass(truth, 0, kEverySensor);
  EXPECT_NE(a.velocities, truth.velocities);
  EXPECT_NE(bits(other.pass(truth, 0, kEverySensor).angles[0]), bits(a.angles[0]));
  PerturbationConfig angles_only;
  angles_only.sensor_noise_joint_angles = 2;
  SenseChannel alone(angles_only, 77);
  EXPECT_EQ(alone.pass(truth, 0, kEverySensor).angles, a.angles);
}

// A closed-loop controller (the mlp, reading every sensor of the sensor vector) feels the noise of
// each sensor it reads, and observing its episode, which measures every sensor, changes nothing.
TEST(SensorNoise, ReachesAClosedLoopControllerThroughEachSensorItReads) {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kMlp;
  s.controller.hidden = {8};
  s.genes = gene_spec(s.controller, s.walker);
  s.sim.max_time = 2;
  s.sim.progress_window = 0;
  const Genome g = random_genomes(s.genes, 1, 9)[0];
  const EvalResult clean = evaluate(s, g);
  const std::vector<std::pair<const char*, double PerturbationConfig::*>> noises = {
      {"joint_angles", &PerturbationConfig::sensor_noise_joint_angles},
      {"joint_velocities", &PerturbationConfig::sensor_noise_joint_velocities},
      {"foot_contacts", &PerturbationConfig::sensor_noise_foot_contacts},
      {"foot_forces", &PerturbationConfig::sensor_noise_foot_forces},
      {"gravity", &PerturbationConfig::sensor_noise_gravity},
      {"angular_velocity", &PerturbationConfig::sensor_noise_angular_velocity},
      {"height", &PerturbationConfig::sensor_noise_height},
  };
  for (const auto& [name, noise] : noises) {
    SCOPED_TRACE(name);
    EvalSettings noisy = s;
    noisy.perturbation.*noise = 0.2;
    const EvalResult r = evaluate(noisy, g);
    EXPECT_NE(bits(r.energy), bits(clean.energy));
    TrajectoryRecorder recorder(1);
    expect_same_bits(r, evaluate(noisy, g, &recorder));
  }
}

// The senses of a recorded episode passed through a channel with noise and a delay of d steps
// are those of the same channel without delay, d steps later; the first d steps see the first.
TEST(SensorDelay, ShiftsARecordedSequenceByExactlyItsSteps) {
  TrajectoryRecorder recorder(1);
  const EvalResult r = evaluate(noisy_settings(0), kWalker, &recorder);
  const std::vector<Senses>& recorded = recorder.measured();
  ASSERT_GT(std::ssize(recorded), 100);
  PerturbationConfig p;
  p.sensor_noise_joint_angles = 1;
  p.sensor_noise_angular_velocity = 5;
  p.sensor_noise_foot_contacts = 0.1;
  for (int d : {1, 7, 60}) {
    SCOPED_TRACE(d);
    SenseChannel undelayed(p, 3);
    p.sensor_delay = d;
    SenseChannel delayed(p, 3);
    p.sensor_delay = 0;
    std::vector<Senses> now;
    for (std::int64_t t = 0; t < std::ssize(recorded); ++t) {
      now.push_back(undelayed.pass(recorded[t], t, kEverySensor));
      const Senses& late = delayed.pass(recorded[t], t, kEverySensor);
      ASSERT_TRUE(same_senses(late, now[std::max<std::int64_t>(0, t - d)])) << t;
      ASSERT_EQ(bits(late.time), bits(recorded[t].time)) << t;
    }
  }
  EXPECT_GT(r.steps, 0);
}

// In an episode, the controller sees at step t what was measured at step t - d: it walks
// differently, every replay the same.
TEST(SensorDelay, TheControllerSeesWhatWasMeasuredDelayStepsBefore) {
  EvalSettings s = noisy_settings(0);
  const Genome& g = kWalker;
  const EvalResult prompt = evaluate(s, g);
  s.perturbation.sensor_delay = 12;
  TrajectoryRecorder recorder(1);
  const EvalResult late = evaluate(s, g, &recorder);
  expect_same_bits(late, evaluate(s, g));
  EXPECT_NE(bits(late.energy), bits(prompt.energy));
  const auto& measured = recorder.measured();
  const auto& seen = recorder.seen();
  ASSERT_EQ(std::ssize(seen), late.steps + 1);
  for (std::int64_t t = 0; t < std::ssize(seen); ++t) {
    ASSERT_TRUE(same_senses(seen[t], measured[std::max<std::int64_t>(0, t - 12)])) << t;
    ASSERT_EQ(bits(seen[t].time), bits(measured[t].time)) << t;
  }
}

// Damage ([damage]): a leg's lower segment missing or short, a joint locked or weak.

EvalSettings damaged_settings(DamageKind kind, DamagedLeg leg = DamagedLeg::kFrontLeft) {
  EvalSettings s = default_settings();
  s.sim.max_time = 8;
  s.damage.kind = kind;
  s.damage.leg = leg;
  return s;
}

TEST(Damage, EachKindChangesTheEpisodeAndReplaysBitForBit) {
  const Genome& g = kWalker;
  const EvalResult whole = evaluate(damaged_settings(DamageKind::kNone), g);
  for (const auto& [kind, name] : kDamageKindNames) {
    if (kind == DamageKind::kNone) continue;
    SCOPED_TRACE(name);
    const EvalSettings s = damaged_settings(kind, DamagedLeg::kHindRight);
    const EvalResult a = evaluate(s, g);
    expect_same_bits(a, evaluate(s, g));
    EXPECT_TRUE(a.valid);
    EXPECT_NE(bits(a.energy), bits(whole.energy));
    // Another leg damaged the same way is another episode.
    EXPECT_NE(bits(evaluate(damaged_settings(kind), g).energy), bits(a.energy));
  }
}

// leg = "drawn": each scenario draws its leg from a stream of its own, so its seed, friction,
// masses and ground are what they are without the draw; the four legs are drawn about equally;
// and a scenario's episode is the one of a job that names its drawn leg.
TEST(Damage, EachScenarioDrawsItsLegAndNothingElseChanges) {
  EvalSettings whole = damaged_settings(DamageKind::kNone);
  whole.scenarios.count = 200;
  whole.scenarios.mode = ScenarioMode::kRedrawn;
  whole.perturbation.friction = {0.5, 1.5};
  EvalSettings drawn = whole;
  drawn.damage.kind = DamageKind::kMissingLower;
  drawn.damage.leg = DamagedLeg::kDrawn;
  std::array<int, 4> counts{};
  const std::vector<Scenario> plain = scenario_set(whole, 5, 3);
  const std::vector<Scenario> set = scenario_set(drawn, 5, 3);
  for (std::size_t k = 0; k < set.size(); ++k) {
    EXPECT_EQ(plain[k].damaged_leg, -1);
    EXPECT_EQ(set[k].seed, plain[k].seed);
    EXPECT_EQ(bits(set[k].friction_scale), bits(plain[k].friction_scale));
    ASSERT_TRUE(set[k].damaged_leg >= 0 && set[k].damaged_leg < 4);
    ++counts[static_cast<std::size_t>(set[k].damaged_leg)];
  }
  for (int c : counts) EXPECT_GT(c, 30);  // of 200: 50 expected
  // Scenario k's walker is damaged on its drawn leg, as a job naming that leg damages it.
  EvalSettings named = drawn;
  named.scenarios.count = 1;
  for (std::size_t k = 0; k < 3; ++k) {
    named.damage.leg = static_cast<DamagedLeg>(set[k].damaged_leg);
    Scenario alone = set[k];
    alone.damaged_leg = -1;
    expect_same_bits(evaluate(drawn, kWalker, set[k]), evaluate(named, kWalker, alone));
  }
}

TEST(Damage, ALockedJointStaysAtItsAngleAndExertsNoTorque) {
  EvalSettings s = damaged_settings(DamageKind::kLocked, DamagedLeg::kFrontRight);
  s.damage.joint = DamagedJoint::kElbow;
  s.damage.angle = -40;
  const int j = s.damage.joint_index();
  TrajectoryRecorder t(1);
  evaluate(s, kWalker, &t);
  const auto& angle = t.joint_angle();
  const auto& torque = t.joint_torque();
  double worst = 0, moved = 0;
  // After the first half second, which brings the straight leg to its lock.
  for (std::int64_t f = 120; f < t.frames(); ++f) {
    const std::size_t at = static_cast<std::size_t>(f * kJoints + j);
    worst = std::max(worst, std::abs(angle[at] * 180 / std::numbers::pi + 40));
    EXPECT_EQ(torque[at], 0.0) << "frame " << f;
    moved = std::max(moved, std::abs(angle[static_cast<std::size_t>(f * kJoints + 1)] -
                                     angle[static_cast<std::size_t>(120 * kJoints + 1)]));
  }
  EXPECT_LT(worst, 2.0);  // degrees: the hinge's limit holds it, softly
  EXPECT_GT(moved, 0.1);  // the front left elbow still walks (rad)
}

TEST(Damage, AWeakMotorExertsAtMostItsFractionOfTheTorqueLimit) {
  EvalSettings s = damaged_settings(DamageKind::kWeak, DamagedLeg::kHindLeft);
  s.damage.joint = DamagedJoint::kShoulder;
  s.damage.fraction = 0.1;
  const int j = s.damage.joint_index();
  TrajectoryRecorder t(1);
  evaluate(s, kWalker, &t);
  double weak = 0, strong = 0;
  for (std::int64_t f = 0; f < t.frames(); ++f) {
    for (int k = 0; k < kJoints; ++k) {
      const double torque = std::abs(t.joint_torque()[static_cast<std::size_t>(f * kJoints + k)]);
      (k == j ? weak : strong) = std::max(k == j ? weak : strong, torque);
    }
  }
  const double limit = 0.1 * s.walker.torque_limit;
  EXPECT_LE(weak, limit * (1 + 1e-9));
  EXPECT_GT(weak, 0.5 * limit);    // it pushes as hard as it may
  EXPECT_GT(strong, 2.0 * limit);  // the others as hard as theirs
}

TEST(Damage, AShortOrMissingLowerSegmentIsShorterInTheWorldAndItsPictures) {
  const WalkerSpec spec;
  for (DamageKind kind : {DamageKind::kShort, DamageKind::kMissingLower}) {
    DamageConfig d;
    d.kind = kind;
    d.leg = DamagedLeg::kFrontRight;
    d.fraction = 0.5;
    const double expected =
        kind == DamageKind::kShort ? 0.5 * spec.lower_leg_length : spec.lower_leg_width;
    EXPECT_DOUBLE_EQ(lower_segment(spec, d, 1).length, expected);
    EXPECT_DOUBLE_EQ(lower_segment(spec, d, 1).mass,
                     spec.lower_leg_mass * expected / spec.lower_leg_length);
    EXPECT_EQ(lower_segment(spec, d, 0).length, spec.lower_leg_length);
    const auto prims = walker_primitives(spec, d);
    for (const Primitive& p : prims) {
      if (p.body == 2 + 2 * 1) {
        EXPECT_DOUBLE_EQ(2 * p.size[1], expected);
      } else if (p.body == 2 + 2 * 0) {
        EXPECT_DOUBLE_EQ(2 * p.size[1], spec.lower_leg_length);
      }
    }
    // In the world the elbow stays where it was: the short segment's centre is higher.
    const WalkerWorld whole(spec), hurt(spec, {}, DriveMode::kSpringDamper, nullptr, d);
    EXPECT_EQ(whole.position(3), hurt.position(3));  // the front right upper segment
    EXPECT_NEAR(hurt.position(4)[1] - hurt.position(3)[1], -(spec.upper_leg_length + expected) / 2,
                1e-12);
  }
}

TEST(Damage, NoneIsTheWholeWalkerBitForBit) {
  EvalSettings s = damaged_settings(DamageKind::kNone);
  const EvalResult whole = evaluate(s, kWalker);
  // Keys that only matter for a damage leave a whole walker as it is.
  s.damage.leg = DamagedLeg::kHindRight;
  s.damage.fraction = 0.2;
  s.damage.angle = 30;
  expect_same_bits(whole, evaluate(s, kWalker));
}

// Bullet's constraint solver ([sim] solver, sor, warm_starting, row_order).

// A choice of the solver other than the default.
struct SolverChoice {
  const char* name;
  void (*set)(SimConfig&);
};
const SolverChoice kSolverChoices[] = {
    {"sor 1.3", [](SimConfig& s) { s.sor = 1.3; }},
    {"sor 0.8 at 5 iterations",
     [](SimConfig& s) {
       s.sor = 0.8;
       s.solver_iterations = 5;
     }},
    {"warm starting 0.95", [](SimConfig& s) { s.warm_starting = 0.95; }},
    {"warm starting 1", [](SimConfig& s) { s.warm_starting = 1; }},
    {"warm starting 0", [](SimConfig& s) { s.warm_starting = 0; }},
    {"randomized", [](SimConfig& s) { s.row_order = RowOrder::kRandomized; }},
    {"nncg", [](SimConfig& s) { s.solver = SolverKind::kNncg; }},
    {"nncg at 5 iterations",
     [](SimConfig& s) {
       s.solver = SolverKind::kNncg;
       s.solver_iterations = 5;
     }},
};

// `s` with every mass of the walker and its torque limit `scale` times larger.
EvalSettings heavier(EvalSettings s, double scale) {
  for (double* mass : {&s.walker.body_mass, &s.walker.head_mass, &s.walker.upper_leg_mass,
                       &s.walker.lower_leg_mass, &s.walker.torque_limit}) {
    *mass *= scale;
  }
  return s;
}

// Each choice is applied (other bits than the default's) and replays bit for bit, twice in a row
// and over many genomes on one thread and on two in another order: the randomized order's
// generator is each world's own, seeded alike. NNCG blows up the shipped walker (walker.hpp), so
// its episodes are checked on a walker 1,000 times heavier too, which it holds together.
TEST(Solver, EachChoiceChangesTheEpisodeAndReplaysBitForBitOnAnyThreads) {
  for (const double scale : {1.0, 1000.0}) {
    EvalSettings today = heavier(default_settings(), scale);
    today.sim.max_time = 8;
    const EvalResult plain = evaluate(today, kWalker);
    ASSERT_TRUE(plain.valid);
    const auto genomes = random_genomes(today.genes, 6, 3);
    for (const SolverChoice& choice : kSolverChoices) {
      SCOPED_TRACE(::testing::Message() << choice.name << ", walker x" << scale);
      EvalSettings s = today;
      choice.set(s.sim);
      const EvalResult a = evaluate(s, kWalker);
      EXPECT_EQ(a.valid, s.sim.solver == SolverKind::kSequentialImpulse || scale > 1);
      expect_same_bits(a, evaluate(s, kWalker));
      EXPECT_NE(bits(a.energy), bits(plain.energy));
      EXPECT_NE(bits(a.distance), bits(plain.distance));
      const auto one = evaluate_batch(s, genomes, 1);
      const std::vector<Genome> reversed(genomes.rbegin(), genomes.rend());
      const auto two = evaluate_batch(s, reversed, 2);
      for (std::size_t k = 0; k < genomes.size(); ++k) {
        SCOPED_TRACE(k);
        expect_same_bits(one[k], two[genomes.size() - 1 - k]);
      }
    }
  }
}

// The defaults stated are the solver of before the keys: the same bits as settings that never
// name them (tests/reference/ holds whole logs of before, which every build reproduces).
TEST(Solver, TheDefaultsStatedAreTheBitsOfBefore) {
  EvalSettings s = default_settings();
  s.sim.max_time = 8;
  const EvalResult plain = evaluate(s, kWalker);
  s.sim.solver = SolverKind::kSequentialImpulse;
  s.sim.sor = 1.0;
  s.sim.warm_starting = 0.85;
  s.sim.row_order = RowOrder::kFixed;
  expect_same_bits(plain, evaluate(s, kWalker));
}

}  // namespace
}  // namespace evowalk
