#pragma once

#include <cstdint>
#include <optional>

#include "episode.hpp"
#include "fields.hpp"
#include "island.hpp"
#include "job.hpp"
#include "registry.hpp"

// The field tables (fields.hpp) of the job's tables that are not an algorithm's: each
// algorithm's table is beside its settings, in its plug-in's header (registry.hpp).
namespace evowalk {

void fields(const RunConfig&, auto&& visit) {
  visit("name", &RunConfig::name);
  visit("seed", &RunConfig::seed, 0, std::int64_t{1} << 62);
  visit("generations", &RunConfig::generations, 1, kMaxGenerations);
  visit("fitness_threshold", &RunConfig::fitness_threshold, -1e12, 1e12);
  visit("output", &RunConfig::output);
  visit({"evaluations", kAddedLater}, &RunConfig::evaluations, 0, kMaxEvaluationBudget);
}

void fields(const TaskConfig& c, auto&& visit) {
  Choices<std::optional<FunctionKind>> kinds = {{std::nullopt, "walker"}};
  for (FunctionKind f : kFunctionKinds) kinds.push_back({f, function_kind_name(f)});
  visit("kind", &TaskConfig::function, kinds);
  visit("dimension", &TaskConfig::dimension, c.function ? function_min_dimension(*c.function) : 1,
        100'000);
}

void fields(const AlgorithmConfig&, auto&& visit) {
  Choices<AlgorithmKind> kinds;
  for (std::string_view name : algorithm_kind_names()) {
    kinds.push_back({*parse_algorithm_kind(name), name});
  }
  visit("kind", &AlgorithmConfig::kind, kinds);
  visit({"islands", kAddedLater}, &AlgorithmConfig::islands, kinds);
}

void fields(const IslandConfig&, auto&& visit) {
  visit("count", &IslandConfig::count, 1, kMaxWalkers);
  visit("topology", &IslandConfig::topology, choices(kTopologyNames));
  visit("interval", &IslandConfig::interval, 1, 10'000'000);
  visit("migrants", &IslandConfig::migrants, 0, 10'000'000);
  visit("select", &IslandConfig::select, choices(kMigrantSelectNames));
  visit("replace", &IslandConfig::replace, choices(kMigrantReplaceNames));
  visit("tournament_size", &IslandConfig::tournament_size, 1, 10'000'000);
  visit("random_degree", &IslandConfig::random_degree, 0, 1e6);
}

void fields(const ParallelConfig&, auto&& visit) {
  visit("threads", &ParallelConfig::threads, 0, 4096);
  visit({"writer_rank", kAddedLater}, &ParallelConfig::writer_rank, choices(kWriterRankNames));
}

void fields(const LogConfig&, auto&& visit) {
  visit("genomes", &LogConfig::genomes, choices(kGenomePolicyNames));
  visit({"state", kAddedLater}, &LogConfig::state, choices(kStatePolicyNames));
}

void fields(const SimConfig&, auto&& visit) {
  visit("timestep", &SimConfig::timestep, 1e-5, 0.05);
  visit("solver_iterations", &SimConfig::solver_iterations, 1, 1000);
  visit("max_time", &SimConfig::max_time, 0.01, 1e6);
  visit("progress_window", &SimConfig::progress_window, 0, 1e6);
  visit("progress_min", &SimConfig::progress_min, -1e3, 1e3);
  visit("blowup_speed", &SimConfig::blowup_speed, 1, 1e6);
  visit({"solver", kAddedLater}, &SimConfig::solver, choices(kSolverKindNames));
  visit({"sor", kAddedLater}, &SimConfig::sor, kSorRange[0], kSorRange[1]);
  visit({"warm_starting", kAddedLater}, &SimConfig::warm_starting, kWarmStartingRange[0],
        kWarmStartingRange[1]);
  visit({"row_order", kAddedLater}, &SimConfig::row_order, choices(kRowOrderNames));
}

void fields(const FitnessConfig&, auto&& visit) {
  visit({"kind", kAddedLater}, &FitnessConfig::kind, choices(kFitnessKindNames));
  visit({"min_speed", kAddedLater}, &FitnessConfig::min_speed, 1e-6, 1e3);
  visit({"cost_weight", kAddedLater}, &FitnessConfig::cost_weight, 0, 1e6);
  visit({"gate_stride", kAddedLater}, &FitnessConfig::gate_stride, 0, 360);
  visit("target_distance", &FitnessConfig::target_distance, 1e-3, 1e6);
  visit("speed_cap", &FitnessConfig::speed_cap, 1e-6, 1e3);
  visit("distance_weight", &FitnessConfig::distance_weight, 0, 1e3);
  visit("speed_weight", &FitnessConfig::speed_weight, 0, 1e3);
}

void fields(const WalkerSpec&, auto&& visit) {
  constexpr double kMinLength = 1e-3, kMaxLength = 100, kMinMass = 1e-3, kMaxMass = 1e4;
  visit("body_size", &WalkerSpec::body_size, kMinLength, kMaxLength);
  visit("body_mass", &WalkerSpec::body_mass, kMinMass, kMaxMass);
  visit("head_radius", &WalkerSpec::head_radius, kMinLength, kMaxLength);
  visit("head_length", &WalkerSpec::head_length, 0, kMaxLength);
  visit("head_mass", &WalkerSpec::head_mass, kMinMass, kMaxMass);
  visit("upper_leg_length", &WalkerSpec::upper_leg_length, kMinLength, kMaxLength);
  visit("upper_leg_width", &WalkerSpec::upper_leg_width, kMinLength, kMaxLength);
  visit("upper_leg_mass", &WalkerSpec::upper_leg_mass, kMinMass, kMaxMass);
  visit("lower_leg_length", &WalkerSpec::lower_leg_length, kMinLength, kMaxLength);
  visit("lower_leg_width", &WalkerSpec::lower_leg_width, kMinLength, kMaxLength);
  visit("lower_leg_mass", &WalkerSpec::lower_leg_mass, kMinMass, kMaxMass);
  visit("leg_attach", &WalkerSpec::leg_attach, -kMaxLength, kMaxLength);
  visit("shoulder_limits", &WalkerSpec::shoulder_limits, -170, 170);
  visit("elbow_limits", &WalkerSpec::elbow_limits, -170, 170);
  visit("torque_limit", &WalkerSpec::torque_limit, 1e-3, 1e6);
  visit("ground_friction", &WalkerSpec::ground_friction, 0, 100);
  visit("leg_friction", &WalkerSpec::leg_friction, 0, 100);
  visit("body_friction", &WalkerSpec::body_friction, 0, 100);
}

void fields(const TerrainConfig&, auto&& visit) {
  visit("kind", &TerrainConfig::kind, choices(kTerrainKindNames));
  visit("length", &TerrainConfig::length, 1, 10'000);
  visit("width", &TerrainConfig::width, 1, 1'000);
  visit("start", &TerrainConfig::start, 0, 1'000);
  visit("resolution", &TerrainConfig::resolution, 0.01, 10);
  visit("amplitude", &TerrainConfig::amplitude, 0, 10);
  visit("wavelength", &TerrainConfig::wavelength, 0.05, 1'000);
  visit("octaves", &TerrainConfig::octaves, 1, 8);
  visit("angle", &TerrainConfig::angle, -45, 45);
  visit("step_height", &TerrainConfig::step_height, 0.001, 10);
  visit("step_depth", &TerrainConfig::step_depth, 0.01, 1'000);
  visit("step_spacing", &TerrainConfig::step_spacing, 0.02, 1'000);
  visit("obstacles", &TerrainConfig::obstacles, 0, 100'000);
  visit("obstacle_size", &TerrainConfig::obstacle_size, 0.01, 100);
  visit("obstacle_height", &TerrainConfig::obstacle_height, 0.001, 100);
  visit({"collision", kAddedLater}, &TerrainConfig::collision, choices(kTerrainCollisionNames));
}

void fields(const DamageConfig&, auto&& visit) {
  visit("kind", &DamageConfig::kind, choices(kDamageKindNames));
  visit("leg", &DamageConfig::leg, choices(kDamagedLegNames));
  visit("joint", &DamageConfig::joint, choices(kDamagedJointNames));
  visit("angle", &DamageConfig::angle, -180, 180);
  visit("fraction", &DamageConfig::fraction, 0, 1);
}

void fields(const PerturbationConfig&, auto&& visit) {
  visit("push_impulse", &PerturbationConfig::push_impulse, 0, 1e4);
  visit("push_interval", &PerturbationConfig::push_interval, 1e-3, 1e6);
  visit("target_noise", &PerturbationConfig::target_noise, 0, 90);
  visit("friction", &PerturbationConfig::friction, 0, 100);
  visit("mass", &PerturbationConfig::mass, 0.01, 100);
  using P = PerturbationConfig;
  visit({"sensor_noise_joint_angles", kAddedLater}, &P::sensor_noise_joint_angles, 0, 90);
  visit({"sensor_noise_joint_velocities", kAddedLater}, &P::sensor_noise_joint_velocities, 0, 1e4);
  visit({"sensor_noise_foot_contacts", kAddedLater}, &P::sensor_noise_foot_contacts, 0, 0.5);
  visit({"sensor_noise_body_tilt", kAddedLater}, &P::sensor_noise_body_tilt, 0, 90);
  visit({"sensor_noise_foot_forces", kAddedLater}, &P::sensor_noise_foot_forces, 0, 1e4);
  visit({"sensor_noise_gravity", kAddedLater}, &P::sensor_noise_gravity, 0, 1);
  visit({"sensor_noise_angular_velocity", kAddedLater}, &P::sensor_noise_angular_velocity, 0, 1e4);
  visit({"sensor_noise_height", kAddedLater}, &P::sensor_noise_height, 0, 10);
  visit({"sensor_delay", kAddedLater}, &P::sensor_delay, 0, kMaxSensorDelay);
}

void fields(const ScenarioConfig&, auto&& visit) {
  visit("count", &ScenarioConfig::count, 1, 10'000);
  visit("mode", &ScenarioConfig::mode, choices(kScenarioModeNames));
  visit("aggregate", &ScenarioConfig::aggregate, choices(kAggregateNames));
  visit("quantile", &ScenarioConfig::quantile, 0, 1);
  visit("seed", &ScenarioConfig::seed, 0, std::int64_t{1} << 62);
}

// Its keys; hidden, inputs and [controller.ranges] are read and resolved by hand.
void fields(const ControllerConfig&, auto&& visit) {
  visit("kind", &ControllerConfig::kind, choices(kControllerKindNames));
  visit("reach_tolerance", &ControllerConfig::reach_tolerance, 0.01, 90);
  visit("sine_spring", &ControllerConfig::sine_spring, 0, 1e5);
  visit("sine_damper", &ControllerConfig::sine_damper, 0, 1e4);
  visit(Key("hidden", kAddedLater), &ControllerConfig::hidden);
  visit(Key("inputs", kAddedLater), &ControllerConfig::inputs, choices(kSensorNames));
}

}  // namespace evowalk
