#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "controller.hpp"
#include "genome.hpp"
#include "walker.hpp"

namespace evowalk {

// The `[sim]` table.
struct SimConfig {
  double timestep = 1.0 / 240.0;  // s, one fixed Bullet step
  int solver_iterations = 10;
  double max_time = 180.0;       // s of simulated time
  double progress_window = 5.0;  // s; 0 disables the progress rule
  double progress_min = 0.2;     // m along +x the walker must advance in every window
  double blowup_speed = 100.0;   // m/s; any body faster than this has exploded
};

// The `[fitness]` table: the seed's formula
// fitness = w_d min(d, target) / target + w_v min(v, cap) / cap, with d and v clamped at 0.
struct FitnessConfig {
  double target_distance = 50.0;  // m; reaching it ends the episode
  double speed_cap = 0.3;         // m/s
  double distance_weight = 0.85;
  double speed_weight = 0.15;
};

// Everything one evaluation depends on: read-only, shared by all threads.
struct EvalSettings {
  WalkerSpec walker;
  SimConfig sim;
  FitnessConfig fitness;
  ControllerConfig controller;
  GeneSpec genes;  // resolved from controller and walker
};

// Default settings (the seed controller, every table at its defaults).
EvalSettings default_settings();

enum class Termination : std::int8_t {
  kTargetReached = 0,
  kNoProgress = 1,
  kMaxTime = 2,
  kBlowUp = 3,
};
const char* termination_name(Termination t);

// The outcome of one evaluation: fitness and every metric.
struct EvalResult {
  double fitness = 0;
  bool valid = true;  // false after a physics blow-up; fitness is then 0
  Termination termination = Termination::kMaxTime;
  double distance = 0;  // m along +x of the body's centre of mass
  double speed = 0;     // m/s, distance / sim_time
  double sim_time = 0;  // s
  std::int64_t steps = 0;
  std::array<double, kLegs> leg_activity{};  // mean |angular velocity| of a leg's joints, rad/s
  double mean_height = 0;                    // m, body centre of mass
  double min_height = 0;
  double mean_tilt = 0;  // deg between the body's up axis and the vertical
  double max_tilt = 0;
  double energy = 0;             // J, sum of |torque x joint velocity| dt over all joints
  double cost_of_transport = 0;  // energy / (m g distance); +inf without forward progress
  double max_limit_excess = 0;   // deg, worst excursion of any joint past its limits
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
};

class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void on_step(const StepView& view) = 0;
};

// Evaluates one genome (already validated) in a fresh world.
EvalResult evaluate(const EvalSettings& settings, const Genome& genome,
                    StepObserver* observer = nullptr);

// Evaluates many genomes with `threads` OpenMP threads (dynamic schedule); result k belongs to
// genome k and does not depend on the thread count or scheduling.
std::vector<EvalResult> evaluate_batch(const EvalSettings& settings,
                                       const std::vector<Genome>& genomes, int threads);

// The result as a JSON object (non-finite numbers as null).
std::string to_json(const EvalResult& result);

}  // namespace evowalk
