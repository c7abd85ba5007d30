#include "scenario.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "check.hpp"
#include "random.hpp"

namespace evowalk {

const char* scenario_mode_name(ScenarioMode mode) { return name_of(kScenarioModeNames, mode); }

const char* aggregate_name(Aggregate aggregate) { return name_of(kAggregateNames, aggregate); }

std::optional<ScenarioMode> parse_scenario_mode(std::string_view name) {
  return parse_name(kScenarioModeNames, name);
}

std::optional<Aggregate> parse_aggregate(std::string_view name) {
  return parse_name(kAggregateNames, name);
}

Scenario make_scenario(const TerrainConfig& terrain, const PerturbationConfig& perturbation,
                       const ScenarioConfig& scenarios, std::uint64_t base_seed, int k,
                       std::int64_t generation, bool draws_leg) {
  const std::int64_t g = scenarios.mode == ScenarioMode::kRedrawn ? generation : 0;
  RandomStream random(base_seed, k, g, 0, Purpose::kScenario);
  Scenario s;
  s.index = k;
  s.seed = random.next_u64();
  s.friction_scale = random.uniform(perturbation.friction[0], perturbation.friction[1]);
  s.mass_scale = random.uniform(perturbation.mass[0], perturbation.mass[1]);
  if (!terrain.plain()) {
    s.terrain = std::make_shared<const Terrain>(make_terrain(terrain, s.seed));
  }
  if (draws_leg) {
    // A stream of its own, so that the scenario's other draws are what they were without it.
    RandomStream leg(base_seed, k, g, 0, Purpose::kDamage);
    s.damaged_leg = static_cast<int>(leg.next_u64() % 4);
  }
  return s;
}

double aggregate(const ScenarioConfig& scenarios, std::span<const double> values) {
  EVOWALK_CHECK(!values.empty());
  if (values.size() == 1) return values[0];
  switch (scenarios.aggregate) {
    case Aggregate::kMean: {
      double sum = 0;
      for (double v : values) sum += v;
      return sum / static_cast<double>(values.size());
    }
    case Aggregate::kMin:
      return *std::min_element(values.begin(), values.end());
    case Aggregate::kQuantile: {
      std::vector<double> sorted(values.begin(), values.end());
      std::sort(sorted.begin(), sorted.end());
      const double position = scenarios.quantile * static_cast<double>(sorted.size() - 1);
      const auto below = static_cast<std::size_t>(std::floor(position));
      const std::size_t above = std::min(below + 1, sorted.size() - 1);
      const double fraction = position - static_cast<double>(below);
      return sorted[below] + (sorted[above] - sorted[below]) * fraction;
    }
  }
  return values[0];
}

}  // namespace evowalk
