#include "episode.hpp"

#include <omp.h>

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <numbers>

#include "check.hpp"
#include "metrics.hpp"
#include "random.hpp"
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

// Folds one scenario's value into the individual's (of n scenarios).
void fold(OverScenarios over, double& into, double value, double n) {
  switch (over) {
    case OverScenarios::kMean:
      into += value / n;
      return;
    case OverScenarios::kMin:
      into = std::min(into, value);
      return;
    case OverScenarios::kMax:
      into = std::max(into, value);
      return;
    case OverScenarios::kSum:
      into += value;
      return;
  }
}

}  // namespace

const char* termination_name(Termination t) { return name_of(kTerminationNames, t); }

EvalSettings default_settings() {
  EvalSettings s;
  s.genes = gene_spec(s.controller, s.walker);
  return s;
}

const char* fitness_kind_name(FitnessKind kind) { return name_of(kFitnessKindNames, kind); }

std::optional<FitnessKind> parse_fitness_kind(std::string_view name) {
  return parse_name(kFitnessKindNames, name);
}

Scenario scenario_of(const EvalSettings& settings, std::uint64_t run_seed, int k,
                     std::int64_t generation) {
  const std::uint64_t base = settings.scenarios.seed != 0 ? settings.scenarios.seed : run_seed;
  return make_scenario(settings.terrain, settings.perturbation, settings.scenarios, base, k,
                       generation);
}

std::vector<Scenario> scenario_set(const EvalSettings& settings, std::uint64_t run_seed,
                                   std::int64_t generation) {
  std::vector<Scenario> set;
  for (int k = 0; k < settings.scenarios.count; ++k) {
    set.push_back(scenario_of(settings, run_seed, k, generation));
  }
  return set;
}

EvalResult evaluate(const EvalSettings& settings, const Genome& genome, StepObserver* observer) {
  return evaluate(settings, genome, scenario_of(settings, 0, 0, 0), observer);
}

GeneSpec function_gene_spec(const TaskConfig& task) {
  EVOWALK_CHECK(task.function && task.dimension >= function_min_dimension(*task.function));
  const auto [lower, upper] = function_bounds(*task.function);
  GeneSpec spec;
  for (int k = 0; k < task.dimension; ++k) spec.genes.push_back({cat("x", k), "1", lower, upper});
  return spec;
}

EvalResult evaluate(const EvalSettings& settings, const Genome& genome, const Scenario& scenario,
                    StepObserver* observer, Interrupt* interrupt) {
  if (settings.task.function) {
    // No physics: the episode's metrics stay at zero.
    EvalResult result;
    result.fitness = -function_value(*settings.task.function, genome);
    return result;
  }
  const SimConfig& sim = settings.sim;
  const PerturbationConfig& perturbation = settings.perturbation;
  const double dt = sim.timestep;
  WalkerSpec walker = settings.walker;
  walker.ground_friction *= scenario.friction_scale;
  walker.body_mass *= scenario.mass_scale;
  walker.head_mass *= scenario.mass_scale;
  WalkerWorld world(walker, sim.solver_iterations, DriveMode::kSpringDamper,
                    scenario.terrain.get());
  const auto controller = make_controller(settings.controller, genome);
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

  std::array<double, kJoints> angles{};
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

  if (observer != nullptr) {
    observer->on_step({0, 0.0, world, *controller, angles, torques, drives, push});
  }
  std::int64_t step = 0;
  while (true) {
    const double t = static_cast<double>(step) * dt;
    controller->update(t, angles, drives);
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
    if (observer != nullptr) {
      observer->on_step({step, static_cast<double>(step) * dt, world, *controller, angles, torques,
                         drives, push});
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
  r.cost_of_transport = r.distance > 0 ? r.energy / (walker.total_mass() * kGravity * r.distance)
                                       : std::numeric_limits<double>::infinity();
  r.fitness = fitness_of(settings.fitness, walker, r);
  return r;
}

namespace {

using Clock = std::chrono::steady_clock;

// A batch's stop as one thread of it sees it: every thread asks `requested` and whether another
// thread gave up; the calling thread also polls, at most every kPollSeconds.
class BatchInterrupt final : public Interrupt {
 public:
  BatchInterrupt(BatchStop& stop, std::atomic<bool>& given_up, bool caller)
      : stop_(stop), given_up_(given_up), caller_(caller && stop.poll) {}

  bool requested() override {
    if (given_up_.load(std::memory_order_relaxed)) return true;
    bool give_up = stop_.requested && stop_.requested();
    if (!give_up && caller_ && Clock::now() >= next_poll_) {
      give_up = stop_.poll();
      next_poll_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(kPollSeconds));
    }
    if (give_up) given_up_.store(true, std::memory_order_relaxed);
    return give_up;
  }

 private:
  BatchStop& stop_;
  std::atomic<bool>& given_up_;
  bool caller_;
  Clock::time_point next_poll_ = Clock::now();
};

}  // namespace

std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<WorkItem>& items, int threads,
                                       BatchStop* stop) {
  std::vector<EvalResult> results(items.size());
  const auto n = static_cast<std::int64_t>(items.size());
  if (stop == nullptr) {
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (std::int64_t k = 0; k < n; ++k) {
      const WorkItem& item = items[k];
      results[k] = evaluate(settings, *item.genome, *item.scenario);
    }
    return results;
  }
  std::atomic<bool> given_up = false;
  // Items done or skipped; the calling thread, out of items, polls until all are, woken by the
  // thread that finishes the last.
  std::atomic<std::int64_t> finished = 0;
  std::mutex mutex;
  std::condition_variable all_finished;
#pragma omp parallel num_threads(threads)
  {
    const bool caller = omp_get_thread_num() == 0;
    BatchInterrupt interrupt(*stop, given_up, caller);
#pragma omp for schedule(dynamic, 1) nowait
    for (std::int64_t k = 0; k < n; ++k) {
      if (!interrupt.requested()) {
        const WorkItem& item = items[k];
        results[k] = evaluate(settings, *item.genome, *item.scenario, nullptr, &interrupt);
      }
      if (finished.fetch_add(1) + 1 == n) {
        const std::lock_guard<std::mutex> lock(mutex);
        all_finished.notify_all();
      }
    }
    if (caller && stop->poll) {
      std::unique_lock<std::mutex> lock(mutex);
      const auto interval = std::chrono::duration<double>(kPollSeconds);
      while (!all_finished.wait_for(lock, interval, [&] { return finished.load() == n; })) {
        lock.unlock();
        interrupt.requested();
        lock.lock();
      }
    }
  }
  stop->given_up = given_up.load();
  return results;
}

std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<Genome>& genomes, int threads) {
  const Scenario scenario = scenario_of(settings, 0, 0, 0);
  std::vector<WorkItem> items;
  for (const Genome& genome : genomes) items.push_back({&genome, &scenario});
  return evaluate_batch(settings, items, threads);
}

EvalResult aggregate_results(const ScenarioConfig& scenarios, std::span<const EvalResult> results) {
  EVOWALK_CHECK(!results.empty());
  if (results.size() == 1) return results[0];
  const auto n = static_cast<double>(results.size());
  EvalResult a;
  for (const Metric& m : kMetrics) {
    if (m.over != OverScenarios::kMin) continue;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (m.real != nullptr) a.*m.real = kInf;
    if (m.legs != nullptr) (a.*m.legs).fill(kInf);
  }
  std::vector<double> fitness;
  std::size_t worst = 0;
  for (std::size_t s = 0; s < results.size(); ++s) {
    const EvalResult& r = results[s];
    fitness.push_back(r.fitness);
    if (r.fitness < results[worst].fitness) worst = s;
    a.valid = a.valid && r.valid;
    for (const Metric& m : kMetrics) {
      if (m.real != nullptr) fold(m.over, a.*m.real, r.*m.real, n);
      if (m.count != nullptr) a.*m.count += r.*m.count;
      if (m.legs != nullptr) {
        std::array<double, kLegs>& into = a.*m.legs;
        for (std::size_t l = 0; l < into.size(); ++l) fold(m.over, into[l], (r.*m.legs)[l], n);
      }
    }
  }
  a.termination = results[worst].termination;
  a.fitness = aggregate(scenarios, fitness);
  return a;
}

}  // namespace evowalk
