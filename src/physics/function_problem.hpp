#pragma once

#include "problem.hpp"

namespace evowalk {

// A benchmark function of kFunctions: the genome is a point x of the function's box in
// task.dimension dimensions, scored without physics as fitness = -f(x); no metric. The
// linear-projection sphere reports its two measures (m0, m1) for quality-diversity methods.
class FunctionProblem final : public Problem {
 public:
  explicit FunctionProblem(FunctionKind kind) : kind_(kind) {}
  std::string describe(const TaskConfig& task) const override;
  GeneSpec genes(const EvalSettings& settings) const override;
  EvalResult evaluate(const EvalSettings& settings, const Genome& genome, const Scenario& scenario,
                      StepObserver* observer, Interrupt* interrupt) const override;
  std::span<const Metric> metrics() const override { return {}; }
  bool has_physics() const override { return false; }
  std::string gene_count_key(const TaskConfig& task) const override;
  FitnessDigits fitness_digits() const override { return FitnessDigits::kSignificant; }
  std::span<const Measure> measures() const override;
  std::vector<double> measure_values(const EvalResult& result) const override;
  void restore_unlogged(const Genome& genome, EvalResult& result) const override;

 private:
  FunctionKind kind_;
};

}  // namespace evowalk
