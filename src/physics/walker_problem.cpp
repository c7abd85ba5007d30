#include "walker_problem.hpp"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "check.hpp"
#include "metrics.hpp"
#include "random.hpp"

namespace evowalk {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kGravity = 9.81;

// Any body further than this from the walker's body has come apart.
double max_spread(const WalkerSpec& s) {
  return 4 * (s.body_size[0] + s.body_size[1] + s.body_size[2] + s.upper_leg_length +
              s.lower_leg_length);
}

// Cost of transport as the weighted fitness counts it: a walker that goes nowhere costs this.
constexpr double kMaxCostOfTransport = 100.0;

double raw_fitness(const FitnessConfig& f, const WalkerSpec& walker, const EvalResult& r) {
  switch (f.kind) {
    case FitnessKind::kSeed: {
      const double d = std::clamp(r.distance, 0.0, f.target_distance);
      const double v = std::clamp(r.speed, 0.0, f.speed_cap);
      return f.distance_weight * d / f.target_distance + f.speed_weight * v / f.speed_cap;
    }
    case FitnessKind::kDistance:
      return r.distance;
    case FitnessKind::kSpeed:
      return r.speed / walker.body_size[0];
    case FitnessKind::kCostOfTransport:
      if (r.speed < f.min_speed) return std::max(0.0, r.speed) / f.min_speed;
      return 1 + 1 / (1 + r.cost_of_transport);
    case FitnessKind::kWeighted:
      return f.distance_weight * r.distance + f.speed_weight * r.speed / walker.body_size[0] -
             f.cost_weight * std::min(r.cost_of_transport, kMaxCostOfTransport);
  }
  return 0;
}

double fitness_of(const FitnessConfig& f, const WalkerSpec& walker, const EvalResult& r) {
  const double raw = raw_fitness(f, walker, r);
  if (f.gate_stride <= 0) return raw;
  double gate = 1;
  // No credit below half the gate, where a frozen leg shakes as it is dragged; full from the gate.
  for (double stride : r.stride) gate = std::min(gate, 2 * stride / f.gate_stride - 1);
  return raw - (1 - std::max(0.0, gate)) * std::abs(raw);
}

// Degrees between the 10th and the 90th percentile of `angles` (rad); 0 for none. Percentiles,
// not the extremes: a single stumble is no stride.
double percentile_range(std::vector<double> angles) {
  if (angles.empty()) return 0;
  const auto at = [&](double q) {
    const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(angles.size() - 1));
    std::nth_element(angles.begin(), angles.begin() + k, angles.end());
    return angles[k];
  };
  const double low = at(0.1);
  return (at(0.9) - low) * kRadToDeg;
}

bool exploded(const WalkerWorld& world, double blowup_speed, double spread) {
  const btVector3 centre = world.body(0).getCenterOfMassPosition();
  for (int b = 0; b < kBodies; ++b) {
    const btRigidBody& body = world.body(b);
    const btVector3& p = body.getCenterOfMassPosition();
    const btVector3& v = body.getLinearVelocity();
    const btVector3& w = body.getAngularVelocity();
    const double sum = p.x() + p.y() + p.z() + v.x() + v.y() + v.z() + w.x() + w.y() + w.z();
    if (!std::isfinite(sum)) return true;
    if (v.length() > blowup_speed || (p - centre).length() > spread) return true;
  }
  return false;
}

}  // namespace

GeneSpec WalkerProblem::genes(const EvalSettings& settings) const {
  return gene_spec(settings.controller, settings.walker);
}

std::span<const Metric> WalkerProblem::metrics() const { return kMetrics; }

namespace {
constexpr Measure kGait[] = {
    {"front_duty", "1", 0, 1,
     "mean duty factor of the front legs (fraction of steps on the ground)"},
    {"hind_duty", "1", 0, 1, "mean duty factor of the hind legs"},
    {"speed", "m/s", -0.5, 2.0, "mean forward speed"},
    {"height", "m", 0, 1.0, "mean height of the body's centre of mass"},
    {"tilt", "deg", 0, 180, "mean angle between the body's up axis and the vertical"},
    // Each leg's own duty factor, as Cully et al. (Nature, 2015) describe a hexapod's gaits.
    {"front_left_duty", "1", 0, 1, "duty factor of the front left leg"},
    {"front_right_duty", "1", 0, 1, "duty factor of the front right leg"},
    {"hind_left_duty", "1", 0, 1, "duty factor of the hind left leg"},
    {"hind_right_duty", "1", 0, 1, "duty factor of the hind right leg"},
};

}  // namespace

std::span<const Measure> WalkerProblem::measures() const { return kGait; }

std::vector<double> WalkerProblem::measure_values(const EvalResult& r) const {
  return {(r.duty_factor[0] + r.duty_factor[1]) / 2,
          (r.duty_factor[2] + r.duty_factor[3]) / 2,
          r.speed,
          r.mean_height,
          r.mean_tilt,
          r.duty_factor[0],
          r.duty_factor[1],
          r.duty_factor[2],
          r.duty_factor[3]};
}

EvalResult WalkerProblem::evaluate(const EvalSettings& settings, const Genome& genome,
                                   const Scenario& scenario, StepObserver* observer,
                                   Interrupt* interrupt) const {
  const SimConfig& sim = settings.sim;
  const PerturbationConfig& perturbation = settings.perturbation;
  const double dt = sim.timestep;
  WalkerSpec walker = settings.walker;
  walker.ground_friction *= scenario.friction_scale;
  walker.body_mass *= scenario.mass_scale;
  walker.head_mass *= scenario.mass_scale;
  EVOWALK_CHECK(!settings.damage.drawn() ||
                (scenario.damaged_leg >= 0 && scenario.damaged_leg < 4));
  const DamageConfig damage = settings.damage.in_scenario(scenario.damaged_leg);
  WalkerWorld world(walker, sim.solver_settings(), DriveMode::kSpringDamper, scenario.terrain.get(),
                    damage);
  const auto controller = make_controller(settings.controller, settings.walker, genome);
  const SensorSet reads = controller_reads(settings.controller);
  // An observer is shown every sensor; the controller is given the same values of those it reads.
  const SensorSet measures = observer != nullptr ? kEverySensor : reads;
  SenseChannel channel(perturbation, scenario.seed);
  const bool seed_fitness = settings.fitness.kind == FitnessKind::kSeed;
  const std::int64_t push_steps =
      perturbation.push_impulse > 0
          ? std::max<std::int64_t>(1, std::llround(perturbation.push_interval / dt))
          : 0;
  const double noise = perturbation.target_noise * std::numbers::pi / 180.0;
  RandomStream push_random(scenario.seed, 0, 0, 0, Purpose::kPush);
  RandomStream noise_random(scenario.seed, 0, 0, 0, Purpose::kNoise);
  std::array<double, 3> push{};

  const std::int64_t max_steps = std::llround(sim.max_time / dt);
  const std::int64_t window_steps =
      sim.progress_window > 0 ? std::max<std::int64_t>(1, std::llround(sim.progress_window / dt))
                              : 0;
  const double spread = max_spread(settings.walker);
  std::array<std::array<double, 2>, kJoints> limits{};
  for (int j = 0; j < kJoints; ++j) {
    limits[j] = settings.walker.joint_limits_rad(j);
  }

  Senses measured;
  std::array<double, kJoints>& angles = measured.angles;  // the episode's own, kept every step
  std::array<double, kJoints> torques{};
  std::array<JointDrive, kJoints> drives{};
  std::array<double, kLegs> travel{};
  std::array<std::int64_t, kLegs> down{};           // steps each foot ended on the ground
  std::array<std::vector<double>, kLegs> shoulder;  // each leg's shoulder angle after every step
  for (auto& a : shoulder) a.reserve(max_steps);
  for (int j = 0; j < kJoints; ++j) angles[j] = world.joint_angle(j);

  const double start_x = world.body(0).getCenterOfMassPosition().x();
  double window_start_x = start_x;
  double x = start_x;
  double height_sum = 0;
  double tilt_sum = 0;
  EvalResult r;
  r.min_height = std::numeric_limits<double>::infinity();

  // The senses of the state after `at` steps, which the controller reads at the start of the next.
  const auto sense = [&](std::int64_t at) -> const Senses& {
    measured.time = static_cast<double>(at) * dt;
    read_senses(world, measures, measured);
    return channel.pass(measured, at, measures);
  };
  const Senses* seen = &sense(0);
  if (observer != nullptr) {
    observer->on_step({0, 0.0, world, *controller, angles, torques, drives, push, measured, *seen});
  }
  Senses given;  // under an observer, what the controller is given of the senses seen
  std::int64_t step = 0;
  while (true) {
    if (observer != nullptr) {
      given = *seen;
      keep_only(reads, given);
    }
    controller->update(observer != nullptr ? given : *seen, drives);
    if (noise > 0) {
      for (JointDrive& drive : drives) drive.target += noise * noise_random.normal();
    }
    for (int j = 0; j < kJoints; ++j) world.set_drive(j, drives[j], dt);
    push = {0, 0, 0};
    if (push_steps > 0 && step > 0 && step % push_steps == 0) {
      const double heading = 2 * std::numbers::pi * push_random.uniform();
      push = {perturbation.push_impulse * std::cos(heading), 0,
              perturbation.push_impulse * std::sin(heading)};
      world.body_to_push().applyCentralImpulse(btVector3(push[0], push[1], push[2]));
    }
    world.step(dt);
    ++step;
    for (int j = 0; j < kJoints; ++j) torques[j] = world.drive_torque(j, dt);

    if (exploded(world, sim.blowup_speed, spread)) {
      r.termination = Termination::kBlowUp;
      r.valid = false;
      break;
    }
    for (int j = 0; j < kJoints; ++j) {
      const double angle = world.joint_angle(j);
      const double velocity = world.joint_velocity(j);
      travel[j / 2] += std::abs(angle - angles[j]);
      r.energy += std::abs(torques[j] * velocity) * dt;
      const double excess = std::max(angle - limits[j][1], limits[j][0] - angle);
      r.max_limit_excess = std::max(r.max_limit_excess, excess);
      angles[j] = angle;
    }
    const std::array<bool, kLegs> feet = world.feet_on_ground();
    for (std::size_t l = 0; l < feet.size(); ++l) {
      down[l] += feet[l] ? 1 : 0;
      shoulder[l].push_back(angles[2 * l]);
    }
    const btRigidBody& body = world.body(0);
    x = body.getCenterOfMassPosition().x();
    const double height = body.getCenterOfMassPosition().y();
    const double up = std::clamp<double>(body.getWorldTransform().getBasis()[1][1], -1.0, 1.0);
    const double tilt = std::acos(up) * kRadToDeg;
    height_sum += height;
    tilt_sum += tilt;
    r.min_height = std::min(r.min_height, height);
    r.max_tilt = std::max(r.max_tilt, tilt);
    seen = &sense(step);
    if (observer != nullptr) {
      observer->on_step({step, static_cast<double>(step) * dt, world, *controller, angles, torques,
                         drives, push, measured, *seen});
    }

    if (seed_fitness && x - start_x >= settings.fitness.target_distance) {
      r.termination = Termination::kTargetReached;
      break;
    }
    if (window_steps > 0 && step % window_steps == 0) {
      if (x - window_start_x < sim.progress_min) {
        r.termination = Termination::kNoProgress;
        break;
      }
      window_start_x = x;
    }
    if (step >= max_steps) {
      r.termination = Termination::kMaxTime;
      break;
    }
    if (interrupt != nullptr && step % kInterruptSteps == 0 && interrupt->requested()) break;
  }

  r.steps = step;
  r.sim_time = static_cast<double>(step) * dt;
  // After a blow-up the last step is not sampled, so there may be no sample at all.
  const auto samples = static_cast<double>(r.termination == Termination::kBlowUp ? step - 1 : step);
  r.mean_height = samples > 0 ? height_sum / samples : 0;
  r.mean_tilt = samples > 0 ? tilt_sum / samples : 0;
  if (samples == 0) r.min_height = 0;
  r.max_limit_excess = std::max(0.0, r.max_limit_excess) * kRadToDeg;
  for (int l = 0; l < kLegs; ++l) {
    r.leg_activity[l] = travel[l] / r.sim_time;
    r.duty_factor[l] = samples > 0 ? static_cast<double>(down[l]) / samples : 0;
    r.stride[l] = percentile_range(shoulder[l]);
  }
  if (!r.valid) {
    // The state after a blow-up is meaningless: keep only what describes the episode.
    r.distance = 0;
    r.speed = 0;
    r.fitness = 0;
    r.cost_of_transport = std::numeric_limits<double>::infinity();
    return r;
  }
  r.distance = x - start_x;
  r.speed = r.distance / r.sim_time;
  // A shorter or missing lower segment weighs less (a whole walker's mass is summed as before).
  const double damaged = lower_segment(walker, damage, damage.leg_index()).mass;
  const double mass = damaged == walker.lower_leg_mass
                          ? walker.total_mass()
                          : walker.total_mass() - walker.lower_leg_mass + damaged;
  r.cost_of_transport = r.distance > 0 ? r.energy / (mass * kGravity * r.distance)
                                       : std::numeric_limits<double>::infinity();
  r.fitness = fitness_of(settings.fitness, walker, r);
  return r;
}

}  // namespace evowalk
