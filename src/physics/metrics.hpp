#pragma once

#include <array>
#include <cstdint>

#include "episode.hpp"

// The metrics of an EvalResult, listed once: aggregate_results, the app layer's reports, the log's
// population/<metric> and scenario/<metric> datasets and `evowalk evaluate`'s text are expansions
// of kMetrics. The verdict (fitness, valid, termination) is not a metric: each of those handles
// it first, in its own way.
namespace evowalk {

// How a metric of an individual comes from its scenarios' (aggregate_results).
enum class OverScenarios : std::int8_t {
  kMean,  // sum of r / n in scenario order
  kMin,   // from +inf
  kMax,   // from 0: every such metric is >= 0
  kSum,   // of a count
};

// One metric: exactly one of `real`, `legs` and `count` is set.
struct Metric {
  constexpr Metric(const char* n, const char* u, double EvalResult::*m, OverScenarios o, int d)
      : name(n), unit(u), over(o), digits(d), real(m) {}
  constexpr Metric(const char* n, const char* u, std::array<double, kLegs> EvalResult::*m,
                   OverScenarios o, int d)
      : name(n), unit(u), over(o), digits(d), legs(m) {}
  constexpr Metric(const char* n, const char* u, std::int64_t EvalResult::*m, OverScenarios o,
                   int d)
      : name(n), unit(u), over(o), digits(d), count(m) {}

  // The key of a report and the text's label; the log's dataset, or per leg one dataset
  // <name>_<leg name> (kLegNames) each.
  const char* name;
  const char* unit;  // the log's unit attribute (a count's dataset has none); "1": no unit
  OverScenarios over;
  int digits;  // decimals in the text
  double EvalResult::*real = nullptr;
  std::array<double, kLegs> EvalResult::*legs = nullptr;  // one value per leg
  std::int64_t EvalResult::*count = nullptr;              // an integer (the log: int64)
};

// In EvalResult's order, which is the reports' and the log's.
inline constexpr std::array<Metric, 14> kMetrics = {{
    {"distance", "m", &EvalResult::distance, OverScenarios::kMean, 4},
    {"speed", "m/s", &EvalResult::speed, OverScenarios::kMean, 4},
    {"sim_time", "s", &EvalResult::sim_time, OverScenarios::kMean, 4},
    {"steps", "1", &EvalResult::steps, OverScenarios::kSum, 0},
    {"leg_activity", "rad/s", &EvalResult::leg_activity, OverScenarios::kMean, 3},
    {"duty_factor", "1", &EvalResult::duty_factor, OverScenarios::kMean, 3},
    {"stride", "deg", &EvalResult::stride, OverScenarios::kMean, 1},
    {"mean_height", "m", &EvalResult::mean_height, OverScenarios::kMean, 4},
    {"min_height", "m", &EvalResult::min_height, OverScenarios::kMin, 4},
    {"mean_tilt", "deg", &EvalResult::mean_tilt, OverScenarios::kMean, 2},
    {"max_tilt", "deg", &EvalResult::max_tilt, OverScenarios::kMax, 2},
    {"energy", "J", &EvalResult::energy, OverScenarios::kMean, 2},
    {"cost_of_transport", "1", &EvalResult::cost_of_transport, OverScenarios::kMean, 4},
    {"max_limit_excess", "deg", &EvalResult::max_limit_excess, OverScenarios::kMax, 3},
}};

// A count sums, nothing else does.
constexpr bool metrics_are_consistent() {
  for (const Metric& m : kMetrics) {
    const int set = (m.real != nullptr) + (m.legs != nullptr) + (m.count != nullptr);
    if (set != 1 || (m.count != nullptr) != (m.over == OverScenarios::kSum)) return false;
  }
  return true;
}
static_assert(metrics_are_consistent());

}  // namespace evowalk
