#include "episode.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "text.hpp"

namespace evowalk {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kGravity = 9.81;

// Any body further than this from the walker's body has come apart.
double max_spread(const WalkerSpec& s) {
  return 4 * (s.body_size[0] + s.body_size[1] + s.body_size[2] + s.upper_leg_length +
              s.lower_leg_length);
}

double fitness_of(const FitnessConfig& f, double distance, double speed) {
  const double d = std::clamp(distance, 0.0, f.target_distance);
  const double v = std::clamp(speed, 0.0, f.speed_cap);
  return f.distance_weight * d / f.target_distance + f.speed_weight * v / f.speed_cap;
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

const char* termination_name(Termination t) {
  switch (t) {
    case Termination::kTargetReached:
      return "target_reached";
    case Termination::kNoProgress:
      return "no_progress";
    case Termination::kMaxTime:
      return "max_time";
    case Termination::kBlowUp:
      return "blow_up";
  }
  return "unknown";
}

EvalSettings default_settings() {
  EvalSettings s;
  s.genes = gene_spec(s.controller, s.walker);
  return s;
}

EvalResult evaluate(const EvalSettings& settings, const Genome& genome, StepObserver* observer) {
  const SimConfig& sim = settings.sim;
  const double dt = sim.timestep;
  WalkerWorld world(settings.walker, sim.solver_iterations);
  const auto controller = make_controller(settings.controller, genome);

  const std::int64_t max_steps = std::llround(sim.max_time / dt);
  const std::int64_t window_steps =
      sim.progress_window > 0 ? std::max<std::int64_t>(1, std::llround(sim.progress_window / dt))
                              : 0;
  const double spread = max_spread(settings.walker);
  std::array<std::array<double, 2>, kJoints> limits{};
  for (int j = 0; j < kJoints; ++j) {
    limits[static_cast<std::size_t>(j)] = settings.walker.joint_limits_rad(j);
  }

  std::array<double, kJoints> angles{};
  std::array<double, kJoints> torques{};
  std::array<JointDrive, kJoints> drives{};
  std::array<double, kLegs> travel{};
  for (int j = 0; j < kJoints; ++j) angles[static_cast<std::size_t>(j)] = world.joint_angle(j);

  const double start_x = world.body(0).getCenterOfMassPosition().x();
  double window_start_x = start_x;
  double x = start_x;
  double height_sum = 0;
  double tilt_sum = 0;
  EvalResult r;
  r.min_height = std::numeric_limits<double>::infinity();

  if (observer != nullptr) {
    observer->on_step({0, 0.0, world, *controller, angles, torques, drives});
  }
  std::int64_t step = 0;
  while (true) {
    const double t = static_cast<double>(step) * dt;
    controller->update(t, angles, drives);
    for (int j = 0; j < kJoints; ++j) world.set_drive(j, drives[static_cast<std::size_t>(j)], dt);
    world.step(dt);
    ++step;
    for (int j = 0; j < kJoints; ++j)
      torques[static_cast<std::size_t>(j)] = world.drive_torque(j, dt);

    if (exploded(world, sim.blowup_speed, spread)) {
      r.termination = Termination::kBlowUp;
      r.valid = false;
      break;
    }
    for (int j = 0; j < kJoints; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const double angle = world.joint_angle(j);
      const double velocity = world.joint_velocity(j);
      travel[uj / 2] += std::abs(angle - angles[uj]);
      r.energy += std::abs(torques[uj] * velocity) * dt;
      const double excess = std::max(angle - limits[uj][1], limits[uj][0] - angle);
      r.max_limit_excess = std::max(r.max_limit_excess, excess);
      angles[uj] = angle;
    }
    const btRigidBody& body = world.body(0);
    x = body.getCenterOfMassPosition().x();
    const double height = body.getCenterOfMassPosition().y();
    const double up = std::clamp(body.getWorldTransform().getBasis()[1][1], -1.0, 1.0);
    const double tilt = std::acos(up) * kRadToDeg;
    height_sum += height;
    tilt_sum += tilt;
    r.min_height = std::min(r.min_height, height);
    r.max_tilt = std::max(r.max_tilt, tilt);
    if (observer != nullptr) {
      observer->on_step(
          {step, static_cast<double>(step) * dt, world, *controller, angles, torques, drives});
    }

    if (x - start_x >= settings.fitness.target_distance) {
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
    r.leg_activity[static_cast<std::size_t>(l)] = travel[static_cast<std::size_t>(l)] / r.sim_time;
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
  r.fitness = fitness_of(settings.fitness, r.distance, r.speed);
  r.cost_of_transport = r.distance > 0
                            ? r.energy / (settings.walker.total_mass() * kGravity * r.distance)
                            : std::numeric_limits<double>::infinity();
  return r;
}

std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<Genome>& genomes, int threads) {
  std::vector<EvalResult> results(genomes.size());
  const auto n = static_cast<std::int64_t>(genomes.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::int64_t k = 0; k < n; ++k) {
    results[static_cast<std::size_t>(k)] = evaluate(settings, genomes[static_cast<std::size_t>(k)]);
  }
  return results;
}

std::string to_json(const EvalResult& r) {
  auto num = [](double v) { return std::isfinite(v) ? to_text(v) : std::string("null"); };
  std::string activity;
  for (int l = 0; l < kLegs; ++l) {
    activity += cat(l > 0 ? "," : "", num(r.leg_activity[static_cast<std::size_t>(l)]));
  }
  return cat("{\"fitness\":", num(r.fitness), ",\"valid\":", r.valid, ",\"termination\":\"",
             termination_name(r.termination), "\",\"distance\":", num(r.distance),
             ",\"speed\":", num(r.speed), ",\"sim_time\":", num(r.sim_time), ",\"steps\":", r.steps,
             ",\"leg_activity\":[", activity, "],\"mean_height\":", num(r.mean_height),
             ",\"min_height\":", num(r.min_height), ",\"mean_tilt\":", num(r.mean_tilt),
             ",\"max_tilt\":", num(r.max_tilt), ",\"energy\":", num(r.energy),
             ",\"cost_of_transport\":", num(r.cost_of_transport),
             ",\"max_limit_excess\":", num(r.max_limit_excess), "}");
}

}  // namespace evowalk
