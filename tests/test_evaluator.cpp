// The evaluator (src/parallel/evaluator.hpp) on one process: while it evaluates a generation it
// calls its progress hook, which lets a sweep's count on this rank serve the other ranks, and the
// hook changes none of the results.
#include "evaluator.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "episode.hpp"
#include "job.hpp"
#include "population.hpp"
#include "test_support.hpp"
#include "transport.hpp"

namespace evowalk {
namespace {

using testing::bits;

// Generation 0 of one island of 4 walkers of `job`, evaluated on 2 threads, with `progress` (if
// any) as the evaluator's hook.
GenerationResults evaluate_once(const Job& job, std::function<void()> progress) {
  SerialTransport transport;
  Evaluator evaluator(job.eval, false, 2, transport);
  evaluator.set_stop([] { return false; }, nullptr);
  if (progress) evaluator.set_progress(std::move(progress));
  std::vector<Population> islands{random_population(job.eval.genes, 4, job.run.seed, 0)};
  EvaluationCost cost;
  return evaluator.evaluate(0, islands, {}, scenario_set(job.eval, job.run.seed, 0), cost);
}

TEST(Evaluator, CallsItsProgressWhileAGenerationIsEvaluatedAndKeepsItsResults) {
  const Job job = parse_job("[sim]\nmax_time = 2.0\n", "e.toml");
  int calls = 0;
  const GenerationResults with = evaluate_once(job, [&] { ++calls; });
  EXPECT_GT(calls, 0);
  ASSERT_FALSE(with.given_up);
  const GenerationResults without = evaluate_once(job, nullptr);
  ASSERT_EQ(with.results.size(), 1u);
  ASSERT_EQ(with.results[0].size(), without.results[0].size());
  for (std::size_t p = 0; p < with.results[0].size(); ++p) {
    EXPECT_EQ(bits(with.results[0][p].fitness), bits(without.results[0][p].fitness));
  }
}

}  // namespace
}  // namespace evowalk
