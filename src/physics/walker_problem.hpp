#pragma once

#include "problem.hpp"

namespace evowalk {

// The quadruped in its physics: the controller's genes, an episode in a fresh Bullet world of the
// scenario, scored as `[fitness]` says, with every metric of kMetrics.
class WalkerProblem final : public Problem {
 public:
  std::string describe(const TaskConfig& /*task*/) const override { return "the walker"; }
  GeneSpec genes(const EvalSettings& settings) const override;
  EvalResult evaluate(const EvalSettings& settings, const Genome& genome, const Scenario& scenario,
                      StepObserver* observer, Interrupt* interrupt) const override;
  std::span<const Metric> metrics() const override;
  bool has_physics() const override { return true; }
  std::string gene_count_key(const TaskConfig& /*task*/) const override { return ""; }
  FitnessDigits fitness_digits() const override { return FitnessDigits::kDecimals; }
  // front_duty, hind_duty (the mean duty factors of the front and the hind legs), speed, height,
  // tilt, and each leg's duty factor (front_left_duty, ..., hind_right_duty).
  std::span<const Measure> measures() const override;
  std::vector<double> measure_values(const EvalResult& result) const override;
};

}  // namespace evowalk
