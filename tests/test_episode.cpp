#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "episode.hpp"
#include "test_support.hpp"
#include "trajectory.hpp"

namespace evowalk {
namespace {

using testing::bits;

// Every field of two results, compared as bits.
void expect_same_bits(const EvalResult& a, const EvalResult& b) {
  EXPECT_EQ(bits(a.fitness), bits(b.fitness));
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.termination, b.termination);
  EXPECT_EQ(bits(a.distance), bits(b.distance));
  EXPECT_EQ(bits(a.speed), bits(b.speed));
  EXPECT_EQ(bits(a.sim_time), bits(b.sim_time));
  EXPECT_EQ(a.steps, b.steps);
  for (std::size_t l = 0; l < kLegs; ++l) {
    EXPECT_EQ(bits(a.leg_activity[l]), bits(b.leg_activity[l]));
  }
  EXPECT_EQ(bits(a.mean_height), bits(b.mean_height));
  EXPECT_EQ(bits(a.min_height), bits(b.min_height));
  EXPECT_EQ(bits(a.mean_tilt), bits(b.mean_tilt));
  EXPECT_EQ(bits(a.max_tilt), bits(b.max_tilt));
  EXPECT_EQ(bits(a.energy), bits(b.energy));
  EXPECT_EQ(bits(a.cost_of_transport), bits(b.cost_of_transport));
  EXPECT_EQ(bits(a.max_limit_excess), bits(b.max_limit_excess));
}

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

using testing::random_genomes;

// A sine genome with every amplitude 0: the walker just stands.
Genome standing_sine_genome(const GeneSpec& spec) {
  Genome g(static_cast<std::size_t>(spec.size()), 0.0);
  g.back() = 1.0;
  for (std::size_t j = 0; j < kJoints; ++j) g[3 * j + 1] = j % 2 == 0 ? 0.0 : -1.0;
  return g;
}

TEST(Episode, SameGenomeTwiceGivesTheSameBitsAndTrajectory) {
  EvalSettings s = default_settings();
  s.sim.max_time = 15;
  const Genome g = random_genomes(s.genes, 1, 42)[0];
  TrajectoryRecorder first(1), second(1);
  const EvalResult a = evaluate(s, g, &first);
  const EvalResult b = evaluate(s, g, &second);
  expect_same_bits(a, b);
  EXPECT_EQ(first.frames(), a.steps + 1);
  EXPECT_TRUE(same_bytes(first.position(), second.position()));
  EXPECT_TRUE(same_bytes(first.orientation(), second.orientation()));
  EXPECT_TRUE(same_bytes(first.joint_angle(), second.joint_angle()));
  EXPECT_TRUE(same_bytes(first.joint_torque(), second.joint_torque()));
  // Observing an episode does not change it.
  expect_same_bits(a, evaluate(s, g));
}

TEST(Episode, ResultsDoNotDependOnThreadsOrOrder) {
  for (ControllerKind kind : {ControllerKind::kSeed, ControllerKind::kSine}) {
    EvalSettings s = default_settings();
    s.controller.kind = kind;
    s.genes = gene_spec(s.controller, s.walker);
    s.sim.max_time = 12;
    const auto genomes = random_genomes(s.genes, 64, 7);
    const auto one = evaluate_batch(s, genomes, 1);
    // The same genomes in a shuffled order, on two threads.
    std::vector<std::size_t> order(genomes.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = (k * 37 + 11) % order.size();
    std::vector<Genome> shuffled;
    for (std::size_t k : order) shuffled.push_back(genomes[k]);
    const auto two = evaluate_batch(s, shuffled, 2);
    for (std::size_t k = 0; k < order.size(); ++k) {
      SCOPED_TRACE(k);
      expect_same_bits(one[order[k]], two[k]);
    }
  }
}

TEST(Episode, ProgressRuleStopsAStandingWalkerAtFiveSeconds) {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kSine;
  s.genes = gene_spec(s.controller, s.walker);
  const EvalResult r = evaluate(s, standing_sine_genome(s.genes));
  EXPECT_EQ(r.termination, Termination::kNoProgress);
  EXPECT_EQ(r.steps, 1200);
  EXPECT_DOUBLE_EQ(r.sim_time, 5.0);
  EXPECT_LT(std::abs(r.distance), 0.2);
  EXPECT_TRUE(r.valid);
}

TEST(Episode, MaxTimeEndsAnEpisodeWithoutProgressRule) {
  EvalSettings s = default_settings();
  s.sim.progress_window = 0;
  s.sim.max_time = 2;
  const EvalResult r = evaluate(s, seed_default_genome());
  EXPECT_EQ(r.termination, Termination::kMaxTime);
  EXPECT_EQ(r.steps, 480);
}

TEST(Episode, FitnessIsTheSeedFormula) {
  EvalSettings s = default_settings();
  s.sim.max_time = 30;
  for (const EvalResult& r : evaluate_batch(s, random_genomes(s.genes, 32, 3), 2)) {
    const double d = std::clamp(r.distance, 0.0, 50.0);
    const double v = std::clamp(r.speed, 0.0, 0.3);
    EXPECT_DOUBLE_EQ(r.fitness, 0.85 * d / 50 + 0.15 * v / 0.3);
    EXPECT_DOUBLE_EQ(r.speed, r.distance / r.sim_time);
    EXPECT_GE(r.fitness, 0.0);
    EXPECT_LE(r.fitness, 1.0);
  }
}

TEST(Episode, ReachingTheTargetEndsTheEpisodeWithFullDistanceScore) {
  EvalSettings s = default_settings();
  s.sim.max_time = 30;
  const auto genomes = random_genomes(s.genes, 64, 9);
  const auto results = evaluate_batch(s, genomes, 2);
  const auto best = std::max_element(results.begin(), results.end(),
                                     [](auto& a, auto& b) { return a.distance < b.distance; });
  ASSERT_GT(best->distance, 1.0) << "no random genome walked a metre";
  const Genome& walker = genomes[static_cast<std::size_t>(best - results.begin())];
  s.fitness.target_distance = 0.5;
  const EvalResult r = evaluate(s, walker);
  EXPECT_EQ(r.termination, Termination::kTargetReached);
  EXPECT_GE(r.distance, 0.5);
  EXPECT_LT(r.steps, best->steps);
  EXPECT_DOUBLE_EQ(r.fitness, 0.85 + 0.15 * std::min(r.speed, 0.3) / 0.3);
}

TEST(Episode, MetricsDescribeTheGait) {
  EvalSettings s = default_settings();
  s.controller.kind = ControllerKind::kSine;
  s.genes = gene_spec(s.controller, s.walker);
  s.sim.progress_window = 0;
  s.sim.max_time = 5;
  const EvalResult still = evaluate(s, standing_sine_genome(s.genes));
  // A standing walker: no leg moves, the body stays up and level, and no distance is covered.
  for (double a : still.leg_activity) EXPECT_LT(a, 0.05);
  EXPECT_GT(still.min_height, 0.7);
  EXPECT_LT(still.max_tilt, 2.0);
  EXPECT_LT(std::abs(still.distance), 0.05);

  // Only the front-left leg oscillates: only its activity is large.
  Genome one_leg = standing_sine_genome(s.genes);
  one_leg[0] = 30;  // front_left_shoulder amplitude
  one_leg[3] = 40;  // front_left_elbow amplitude
  const EvalResult r = evaluate(s, one_leg);
  EXPECT_GT(r.leg_activity[0], 1.0);
  for (std::size_t l = 1; l < kLegs; ++l) EXPECT_LT(r.leg_activity[l], 0.5 * r.leg_activity[0]);
  EXPECT_GT(r.energy, still.energy);
}

}  // namespace
}  // namespace evowalk
