#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>

#include "names.hpp"
#include "terrain.hpp"

namespace evowalk {

// The `[perturbation]` table: what disturbs a walker, drawn per scenario from its seed.
struct PerturbationConfig {
  double push_impulse = 0.0;   // N s of each push to the body, horizontal; 0: no pushes
  double push_interval = 2.0;  // s between pushes, the first after one interval
  double target_noise = 0.0;   // deg, standard deviation of noise on every joint target, each step
  std::array<double, 2> friction{1.0, 1.0};  // range of the factor on the ground's friction
  std::array<double, 2> mass{1.0, 1.0};      // range of the factor on the body's mass (with head)
  // What the controller senses (never the metrics): Gaussian noise of each sensor, a standard
  // deviation in the unit job files give it, drawn afresh each step (foot contacts instead read
  // wrong with a probability); then a delay, in steps, before the controller reads it. The clock
  // is the controller's own: never noised nor delayed.
  double sensor_noise_joint_angles = 0.0;      // deg
  double sensor_noise_joint_velocities = 0.0;  // deg/s
  double sensor_noise_foot_contacts = 0.0;     // probability that a contact reads wrong
  double sensor_noise_body_tilt = 0.0;         // deg
  double sensor_noise_foot_forces = 0.0;       // N
  double sensor_noise_gravity = 0.0;           // each component of the unit vector
  double sensor_noise_angular_velocity = 0.0;  // deg/s, each component
  double sensor_noise_height = 0.0;            // m
  int sensor_delay = 0;                        // steps

  // Whether the controller senses the walker exactly as it is.
  bool senses_exact() const {
    return sensor_noise_joint_angles == 0 && sensor_noise_joint_velocities == 0 &&
           sensor_noise_foot_contacts == 0 && sensor_noise_body_tilt == 0 &&
           sensor_noise_foot_forces == 0 && sensor_noise_gravity == 0 &&
           sensor_noise_angular_velocity == 0 && sensor_noise_height == 0 && sensor_delay == 0;
  }
  bool none() const {
    return push_impulse == 0 && target_noise == 0 && friction == std::array{1.0, 1.0} &&
           mass == std::array{1.0, 1.0} && senses_exact();
  }
};

enum class ScenarioMode : std::int8_t { kFixed = 0, kRedrawn = 1 };
enum class Aggregate : std::int8_t { kMean = 0, kMin = 1, kQuantile = 2 };

inline constexpr std::array<Named<ScenarioMode>, 2> kScenarioModeNames = {{
    {ScenarioMode::kFixed, "fixed"},
    {ScenarioMode::kRedrawn, "redrawn"},
}};
inline constexpr std::array<Named<Aggregate>, 3> kAggregateNames = {{
    {Aggregate::kMean, "mean"},
    {Aggregate::kMin, "min"},
    {Aggregate::kQuantile, "quantile"},
}};

const char* scenario_mode_name(ScenarioMode mode);  // "fixed" or "redrawn"
const char* aggregate_name(Aggregate aggregate);    // "mean", "min" or "quantile"
// The mode, or the aggregate, called `name`; nullopt if there is none.
std::optional<ScenarioMode> parse_scenario_mode(std::string_view name);
std::optional<Aggregate> parse_aggregate(std::string_view name);

// The `[scenarios]` table: every evaluation runs `count` scenarios (terrain seed, pushes,
// randomized friction and mass) and its fitness aggregates theirs.
struct ScenarioConfig {
  int count = 1;
  ScenarioMode mode = ScenarioMode::kFixed;  // the same set all run, or a new set each generation
  Aggregate aggregate = Aggregate::kMean;
  double quantile = 0.25;  // for kQuantile: linear between order statistics, as numpy's default
  std::uint64_t seed = 0;  // keys every scenario; 0: the run's seed
};

// One scenario, as evaluated: everything random in it comes from `seed`.
struct Scenario {
  int index = 0;           // in its set
  std::uint64_t seed = 0;  // keys its terrain, pushes and target noise
  double friction_scale = 1.0;
  double mass_scale = 1.0;
  std::shared_ptr<const Terrain> terrain;  // null: the plane y = 0
  // The leg a `[damage] leg = "drawn"` strikes in this scenario (0 to 3, drawn uniformly from
  // the stream (base seed, k, g, 0, kDamage) whatever the damage), -1 where none is drawn.
  int damaged_leg = -1;
};

// Scenario k of the set of `generation` (ignored for fixed sets) under `base_seed`; with
// `draws_leg`, the leg its damage strikes too.
Scenario make_scenario(const TerrainConfig& terrain, const PerturbationConfig& perturbation,
                       const ScenarioConfig& scenarios, std::uint64_t base_seed, int k,
                       std::int64_t generation, bool draws_leg = false);

// The aggregate of `values` (one per scenario, in scenario order; not empty).
double aggregate(const ScenarioConfig& scenarios, std::span<const double> values);

}  // namespace evowalk
