#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gaussian_process.hpp"
#include "test_support.hpp"
#include "trial_and_error.hpp"

namespace evowalk {
namespace {

using testing::bits;

TEST(Matern52, IsTheVarianceAtZeroAndFallsAsThePaperWritesIt) {
  const GpSettings s{0.4, 2.0, 1e-3};
  EXPECT_EQ(matern52(0, s), 2.0);
  // At d = rho: (1 + sqrt 5 + 5 / 3) exp(-sqrt 5), times the variance.
  EXPECT_NEAR(matern52(0.4, s), 2.0 * (1 + std::sqrt(5.0) + 5.0 / 3) * std::exp(-std::sqrt(5.0)),
              1e-15);
  double before = matern52(0, s);
  for (double d = 0.05; d < 3; d += 0.05) {
    EXPECT_LT(matern52(d, s), before) << d;
    before = matern52(d, s);
  }
  EXPECT_LT(matern52(4, s), 1e-6);
}

TEST(GaussianProcess, WithoutObservationsPredictsThePriorAndTheKernelsSd) {
  const GaussianProcess gp(2, {0.4, 4.0, 1e-3});
  const std::vector<double> x = {0.3, 0.7};
  EXPECT_EQ(gp.predict(x, 1.25).mean, 1.25);
  EXPECT_EQ(gp.predict(x, 1.25).sd, 2.0);
}

TEST(GaussianProcess, OneObservationMovesThePredictionAsTheClosedFormSays) {
  const GpSettings s{0.4, 1.0, 0.01};
  GaussianProcess gp(1, s);
  const std::vector<double> x = {0.5}, near = {0.6}, far = {0.5 + 10};
  gp.observe(x, 2.0, 0.5);  // prior 2, measured 0.5
  const double shrink = s.variance / (s.variance + s.noise);
  EXPECT_NEAR(gp.predict(x, 2.0).mean, 2.0 + shrink * (0.5 - 2.0), 1e-14);
  EXPECT_NEAR(gp.predict(x, 2.0).sd, std::sqrt(s.variance - s.variance * shrink), 1e-14);
  // A neighbour keeps its own prior, corrected by k(0.1) / (variance + noise) of the residual.
  const double k = matern52(0.1, s);
  EXPECT_NEAR(gp.predict(near, 1.0).mean, 1.0 + k / (1 + s.noise) * (0.5 - 2.0), 1e-14);
  EXPECT_NEAR(gp.predict(near, 1.0).sd, std::sqrt(1 - k * k / (1 + s.noise)), 1e-14);
  // Far away the trial says nothing.
  EXPECT_NEAR(gp.predict(far, 1.0).mean, 1.0, 1e-12);
  EXPECT_NEAR(gp.predict(far, 1.0).sd, 1.0, 1e-12);
}

TEST(GaussianProcess, TwoObservationsSolveTheTwoByTwoSystem) {
  const GpSettings s{0.3, 1.5, 0.02};
  GaussianProcess gp(2, s);
  const std::vector<double> a = {0.1, 0.2}, b = {0.3, 0.1}, x = {0.2, 0.2};
  gp.observe(a, 1.0, 0.2);
  gp.observe(b, 0.5, 0.9);
  ASSERT_EQ(gp.observations(), 2);
  const double kab = matern52(std::hypot(0.2, 0.1), s), kaa = s.variance + s.noise;
  const double det = kaa * kaa - kab * kab;
  const double ra = 0.2 - 1.0, rb = 0.9 - 0.5;
  const double wa = (kaa * ra - kab * rb) / det, wb = (kaa * rb - kab * ra) / det;
  const double kxa = matern52(0.1, s), kxb = matern52(std::hypot(0.1, 0.1), s);
  EXPECT_NEAR(gp.predict(x, 0.7).mean, 0.7 + kxa * wa + kxb * wb, 1e-13);
  const double quad = (kaa * kxa * kxa - 2 * kab * kxa * kxb + kaa * kxb * kxb) / det;
  EXPECT_NEAR(gp.predict(x, 0.7).sd, std::sqrt(s.variance - quad), 1e-13);
}

// A line of five elites: two close together at the top, two far away.
BehaviourMap line_map() { return {1, {0.0, 0.05, 0.1, 0.8, 0.9}, {1.0, 0.99, 0.98, 0.7, 0.6}}; }

TEST(TrialAndError, TriesTheMapsBestFirstThenMovesAwayFromAFailure) {
  const BehaviourMap map = line_map();
  TrialAndError search(map, {{0.2, 1.0, 1e-3}, 0.05, 0.9});
  EXPECT_FALSE(search.done());
  ASSERT_EQ(search.next(), 0);
  search.tell(0, 0.1);  // the best gait fails on the damaged walker
  EXPECT_LT(search.means()[1], 0.7);
  EXPECT_LT(search.means()[2], 0.7);
  EXPECT_NEAR(search.means()[3], 0.7, 0.01);  // far away: barely corrected
  EXPECT_FALSE(search.done());                // 0.1 < 0.9 x 0.7
  ASSERT_EQ(search.next(), 3);
  search.tell(3, 0.68);
  EXPECT_TRUE(search.done());  // 0.68 >= 0.9 x the best prediction, now about 0.68
  EXPECT_EQ(search.best_trial(), 0.68);
  EXPECT_NEAR(search.best_prediction(), 0.68, 0.01);
}

TEST(TrialAndError, NeverTriesACellTwiceAndEndsWhenEveryCellWasTried) {
  const BehaviourMap map = line_map();
  TrialAndError search(map, {{0.2, 1.0, 1e-3}, 0.05, 1.0});
  std::vector<int> tried;
  for (int t = 0; t < map.size(); ++t) {
    const int cell = search.next();
    ASSERT_GE(cell, 0);
    EXPECT_EQ(std::count(tried.begin(), tried.end(), cell), 0);
    tried.push_back(cell);
    search.tell(cell, -1.0);  // every gait walks backwards: never done
    EXPECT_FALSE(search.done());
  }
  EXPECT_EQ(search.next(), -1);
}

TEST(TrialAndError, EqualBoundsGoToTheLowestCellAndTheSameTrialsGiveTheSameBits) {
  const BehaviourMap map{2, {0.1, 0.1, 0.9, 0.9, 0.5, 0.5}, {1.0, 1.0, 0.5}};
  TrialAndError a(map, {}), b(map, {});
  EXPECT_EQ(a.next(), 0);
  a.tell(0, 0.2), b.tell(0, 0.2);
  a.tell(2, 0.3), b.tell(2, 0.3);
  for (int c = 0; c < map.size(); ++c) {
    EXPECT_EQ(bits(a.means()[c]), bits(b.means()[c]));
    EXPECT_EQ(bits(a.sds()[c]), bits(b.sds()[c]));
  }
  EXPECT_EQ(a.next(), 1);
}

}  // namespace
}  // namespace evowalk
