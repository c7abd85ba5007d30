#include "function_problem.hpp"

#include <array>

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
  restore_unlogged(genome, result);
  return result;
}

namespace {
// The linear-projection sphere's measures, with pyribs' ranges for 100 dimensions: 50
// coordinates of at most 5.12 each (give map_elites.lower and upper for another dimension).
constexpr std::array<Measure, 2> kProjectionMeasures = {{
    {"m0", "1", -256.0, 256.0,
     "the sum of the first half of x, a coordinate outside [-5.12, 5.12] taken as 5.12 / x"},
    {"m1", "1", -256.0, 256.0, "the same of the second half"},
}};
}  // namespace

std::span<const Measure> FunctionProblem::measures() const {
  if (benchmark_function(kind_).measures == 0) return {};
  return kProjectionMeasures;
}

std::vector<double> FunctionProblem::measure_values(const EvalResult& result) const {
  const auto n = static_cast<std::size_t>(benchmark_function(kind_).measures);
  return {result.function_measures.begin(), result.function_measures.begin() + n};
}

void FunctionProblem::restore_unlogged(const Genome& genome, EvalResult& result) const {
  const BenchmarkFunction& f = benchmark_function(kind_);
  if (f.measure != nullptr) f.measure(genome, result.function_measures);
}

std::string FunctionProblem::gene_count_key(const TaskConfig& task) const {
  return cat("task.dimension = ", task.dimension);
}

}  // namespace evowalk
