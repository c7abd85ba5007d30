#include "function_problem.hpp"

#include "check.hpp"
#include "text.hpp"

namespace evowalk {

GeneSpec function_gene_spec(const TaskConfig& task) {
  EVOWALK_CHECK(task.function && task.dimension >= function_min_dimension(*task.function));
  const auto [lower, upper] = function_bounds(*task.function);
  GeneSpec spec;
  for (int k = 0; k < task.dimension; ++k) spec.genes.push_back({cat("x", k), "1", lower, upper});
  return spec;
}

std::string FunctionProblem::describe(const TaskConfig& /*task*/) const {
  return cat("the function ", function_kind_name(kind_));
}

GeneSpec FunctionProblem::genes(const EvalSettings& settings) const {
  EVOWALK_CHECK(settings.task.function == kind_);
  return function_gene_spec(settings.task);
}

EvalResult FunctionProblem::evaluate(const EvalSettings& /*settings*/, const Genome& genome,
                                     const Scenario& /*scenario*/, StepObserver* /*observer*/,
                                     Interrupt* /*interrupt*/) const {
  // No physics: the episode's metrics stay at zero.
  EvalResult result;
  result.fitness = -function_value(kind_, genome);
  return result;
}

std::string FunctionProblem::gene_count_key(const TaskConfig& task) const {
  return cat("task.dimension = ", task.dimension);
}

}  // namespace evowalk
