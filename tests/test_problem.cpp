#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "episode.hpp"
#include "function_problem.hpp"
#include "problem.hpp"
#include "walker_problem.hpp"

namespace evowalk {
namespace {

TEST(Problem, TheWalkerIsTheDefaultTask) {
  const EvalSettings s = default_settings();
  const Problem& problem = problem_of(s.task);
  EXPECT_NE(dynamic_cast<const WalkerProblem*>(&problem), nullptr);
  EXPECT_EQ(problem.describe(s.task), "the walker");
  EXPECT_TRUE(problem.has_physics());
  EXPECT_EQ(problem.metrics().size(), kMetrics.size());
  EXPECT_EQ(problem.gene_count_key(s.task), "");
  EXPECT_EQ(problem.genes(s).size(), gene_spec(s.controller, s.walker).size());
}

TEST(Problem, EveryBenchmarkFunctionIsAProblemOfItsOwn) {
  for (const BenchmarkFunction& f : kFunctions) {
    EvalSettings s = default_settings();
    s.task.function = f.value;
    s.task.dimension = 3;
    const Problem& problem = problem_of(s.task);
    ASSERT_NE(dynamic_cast<const FunctionProblem*>(&problem), nullptr) << f.name;
    EXPECT_EQ(problem.describe(s.task), std::string("the function ") + f.name);
    EXPECT_FALSE(problem.has_physics());
    EXPECT_TRUE(problem.metrics().empty());
    EXPECT_EQ(problem.gene_count_key(s.task), "task.dimension = 3");
    const GeneSpec genes = problem.genes(s);
    ASSERT_EQ(genes.size(), 3);
    EXPECT_EQ(genes.genes[2].name, "x2");
    EXPECT_EQ(genes.genes[0].lower, f.lower);
    EXPECT_EQ(genes.genes[0].upper, f.upper);
    const Genome x = {0.5, -1.0, 2.0};
    const EvalResult r = evaluate(s, x);
    EXPECT_EQ(r.fitness, -f.formula(x));
    EXPECT_EQ(r.steps, 0);
    // Its measures, the linear-projection sphere's two, reach a search as descriptors.
    ASSERT_EQ(std::ssize(problem.measures()), f.measures) << f.name;
    const std::vector<double> values = problem.measure_values(r);
    ASSERT_EQ(std::ssize(values), f.measures);
    if (f.measures > 0) {
      EXPECT_STREQ(problem.measures()[1].name, "m1");
      EXPECT_EQ(values, (std::vector<double>{0.5, -1.0 + 2.0}));
    }
  }
}

TEST(Problem, TheFunctionTableNamesEveryKind) {
  ASSERT_EQ(kFunctionKindNames.size(), kFunctions.size());
  for (std::size_t k = 0; k < kFunctions.size(); ++k) {
    EXPECT_EQ(kFunctionKinds[k], kFunctions[k].value);
    EXPECT_STREQ(function_kind_name(kFunctions[k].value), kFunctions[k].name);
    EXPECT_EQ(function_min_dimension(kFunctions[k].value), kFunctions[k].min_dimension);
  }
}

}  // namespace
}  // namespace evowalk
