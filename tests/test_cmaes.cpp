#include "cmaes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "functions.hpp"
#include "random.hpp"
#include "test_support.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTarget = 1e-8;

// Bitwise equality of two vectors (== on every double; none of these is NaN).
bool same(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

// The initial mean of a run: uniform in the unit box from the (seed, 0, 0, 0, kInitial) stream.
Eigen::VectorXd initial_mean(int n, std::uint64_t seed) {
  RandomStream stream(seed, 0, 0, 0, Purpose::kInitial);
  Eigen::VectorXd mean(n);
  for (int i = 0; i < n; ++i) mean(i) = stream.uniform();
  return mean;
}

// The point of the function's box that a (repaired) genotype stands for.
Eigen::VectorXd phenotype(FunctionKind kind, const Eigen::VectorXd& genotype) {
  const auto [lower, upper] = function_bounds(kind);
  return (lower + genotype.array() * (upper - lower)).matrix();
}

// Evaluations (whole generations of the default lambda) until the best f so far is at most
// kTarget, with fitness -f; kInf if max_evaluations pass first.
double evaluations_to_target(FunctionKind kind, int n, bool separable, std::uint64_t seed,
                             int max_evaluations) {
  const CmaesConfig config{cmaes_default_lambda(n), 0.3, separable};
  const auto lambda = static_cast<std::size_t>(config.lambda);
  Cmaes cmaes(n, config, initial_mean(n, seed));
  std::vector<Eigen::VectorXd> genotypes(lambda);
  std::vector<double> fitness(lambda);
  std::vector<bool> injected(lambda, false);
  double best = kInf;
  int evaluations = 0;
  for (std::uint64_t generation = 0; evaluations < max_evaluations; ++generation) {
    for (std::size_t k = 0; k < lambda; ++k) {
      genotypes[k] = cmaes.sample(seed, 0, generation, k);
      injected[k] = repair_into_unit_box(genotypes[k]);
      const double f = function_value(kind, phenotype(kind, genotypes[k]));
      best = std::min(best, f);
      fitness[k] = -f;
    }
    evaluations += config.lambda;
    if (best <= kTarget) return evaluations;
    cmaes.update(genotypes, fitness, injected);
  }
  return kInf;
}

// Median over seeds 1..5 of evaluations_to_target, and how many seeds missed the target.
struct Runs {
  double median;
  int failures;
};
Runs five_runs(FunctionKind kind, int n, bool separable, int max_evaluations) {
  std::vector<double> runs;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    runs.push_back(evaluations_to_target(kind, n, separable, seed, max_evaluations));
  }
  std::sort(runs.begin(), runs.end());
  return {runs[2], static_cast<int>(std::count(runs.begin(), runs.end(), kInf))};
}

// One generation of samples of `cmaes` with fitness -sphere (around 0.5 in the unit box).
void sphere_generation(Cmaes& cmaes, std::uint64_t seed, std::uint64_t generation) {
  const auto lambda = static_cast<std::size_t>(cmaes.config().lambda);
  std::vector<Eigen::VectorXd> genotypes(lambda);
  std::vector<double> fitness(lambda);
  for (std::size_t k = 0; k < lambda; ++k) {
    genotypes[k] = cmaes.sample(seed, 0, generation, k);
    fitness[k] = -(genotypes[k].array() - 0.5).square().sum();
  }
  cmaes.update(genotypes, fitness, std::vector<bool>(lambda, false));
}

TEST(Functions, NamesRoundTrip) {
  for (FunctionKind kind : kFunctionKinds) {
    EXPECT_EQ(parse_function_kind(function_kind_name(kind)), kind);
  }
  EXPECT_EQ(std::string(function_kind_name(FunctionKind::kEllipsoid)), "ellipsoid");
  EXPECT_EQ(parse_function_kind("Sphere"), std::nullopt);
  EXPECT_EQ(parse_function_kind(""), std::nullopt);
}

TEST(Functions, ConventionalBounds) {
  EXPECT_EQ(function_bounds(FunctionKind::kSphere), std::make_pair(-5.0, 5.0));
  EXPECT_EQ(function_bounds(FunctionKind::kRosenbrock), std::make_pair(-5.0, 10.0));
  EXPECT_EQ(function_bounds(FunctionKind::kRastrigin), std::make_pair(-5.12, 5.12));
  EXPECT_EQ(function_bounds(FunctionKind::kAckley), std::make_pair(-32.768, 32.768));
  EXPECT_EQ(function_bounds(FunctionKind::kEllipsoid), std::make_pair(-5.0, 5.0));
  EXPECT_EQ(function_bounds(FunctionKind::kLinearProjectionSphere), std::make_pair(-100.0, 100.0));
}

// pyribs' examples/sphere.py: objective 100 (1 - sum (x - 2.048)^2 / (n 7.168^2)), which is
// 100 - f; measures the sums of each half, a coordinate beyond 5.12 in size taken as 5.12 / x.
TEST(Functions, TheLinearProjectionSphereIsPyribs) {
  const FunctionKind kind = FunctionKind::kLinearProjectionSphere;
  EXPECT_EQ(std::string(function_kind_name(kind)), "lp_sphere");
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(100);
  EXPECT_NEAR(100 - function_value(kind, zero), 91.837, 5e-4);  // pyribs: about 91.84 at x0
  // The worst corner of [-5.12, 5.12]^n scores 0.
  EXPECT_NEAR(100 - function_value(kind, Eigen::VectorXd::Constant(6, -5.12)), 0.0, 1e-12);
  const std::vector<double> x = {1.0, 6.0, -10.0, 2.0, 5.12};
  std::array<double, 2> m{};
  benchmark_function(kind).measure(x, m);
  EXPECT_EQ(m[0], 1.0 + 5.12 / 6.0);           // the first half: x0, x1
  EXPECT_EQ(m[1], 5.12 / -10.0 + 2.0 + 5.12);  // the rest; 5.12 itself stays
  EXPECT_EQ(benchmark_function(kind).measures, 2);
}

TEST(Functions, ZeroAtTheOptimum) {
  for (FunctionKind kind : kFunctionKinds) {
    for (int n : {1, 2, 3, 10, 30}) {
      if (n < function_min_dimension(kind)) continue;
      const double at = benchmark_function(kind).optimum;
      const Eigen::VectorXd optimum = Eigen::VectorXd::Constant(n, at);
      EXPECT_EQ(function_value(kind, optimum), 0.0) << function_kind_name(kind) << " n=" << n;
      // The optimum lies inside the box, and a nearby point is worse.
      const auto [lower, upper] = function_bounds(kind);
      EXPECT_LT(lower, at);
      EXPECT_GT(upper, at);
      Eigen::VectorXd near = optimum;
      near(0) += 1e-3;
      EXPECT_GT(function_value(kind, near), 0.0) << function_kind_name(kind) << " n=" << n;
    }
  }
  EXPECT_EQ(function_min_dimension(FunctionKind::kRosenbrock), 2);
  EXPECT_EQ(function_min_dimension(FunctionKind::kSphere), 1);
}

TEST(Functions, KnownValues) {
  const std::vector<double> x123 = {1.0, 2.0, 3.0};
  EXPECT_EQ(function_value(FunctionKind::kSphere, x123), 14.0);
  // 100 (2 - 1)^2 + 0^2 + 100 (3 - 4)^2 + 1^2.
  EXPECT_EQ(function_value(FunctionKind::kRosenbrock, x123), 201.0);
  EXPECT_EQ(function_value(FunctionKind::kRosenbrock, std::vector<double>{0.0, 0.0}), 1.0);
  // The local minimum near (-1, 1) of the 2-D function is worse than the global one.
  EXPECT_EQ(function_value(FunctionKind::kRosenbrock, std::vector<double>{-1.0, 1.0}), 4.0);
  // 0.25 + 10 (1 - cos(pi)) per coordinate; integers are local minima of value x^2.
  EXPECT_NEAR(function_value(FunctionKind::kRastrigin, std::vector<double>{0.5, -0.5}), 40.5,
              1e-12);
  EXPECT_NEAR(function_value(FunctionKind::kRastrigin, x123), 14.0, 1e-12);
  // 20 (1 - exp(-0.2)) at any point of integer coordinates of rms 1.
  EXPECT_NEAR(function_value(FunctionKind::kAckley, std::vector<double>{1.0, -1.0}),
              20.0 * (1.0 - std::exp(-0.2)), 1e-12);
  EXPECT_NEAR(function_value(FunctionKind::kAckley, std::vector<double>{0.5}),
              20.0 * (1.0 - std::exp(-0.1)) + std::numbers::e - std::exp(-1.0), 1e-12);
  EXPECT_EQ(function_value(FunctionKind::kEllipsoid, std::vector<double>{1.0, 1.0, 1.0}),
            1.0 + 1e3 + 1e6);
  EXPECT_EQ(function_value(FunctionKind::kEllipsoid, std::vector<double>{0.0, 0.0, 2.0}), 4e6);
  EXPECT_EQ(function_value(FunctionKind::kEllipsoid, std::vector<double>{3.0}), 9.0);
  // The Eigen overload agrees with the span one.
  EXPECT_EQ(function_value(FunctionKind::kSphere, Eigen::Vector3d(1.0, 2.0, 3.0).eval()), 14.0);
}

TEST(Cmaes, DefaultLambda) {
  EXPECT_EQ(cmaes_default_lambda(1), 4);
  EXPECT_EQ(cmaes_default_lambda(2), 6);
  EXPECT_EQ(cmaes_default_lambda(10), 10);
  EXPECT_EQ(cmaes_default_lambda(100), 17);
}

TEST(Cmaes, RepairClampsIntoTheUnitBoxAndSaysWhetherItDidAnything) {
  Eigen::VectorXd inside(4);
  inside << 0.0, 1e-300, 0.5, 1.0;
  Eigen::VectorXd y = inside;
  EXPECT_FALSE(repair_into_unit_box(y));
  EXPECT_TRUE(same(y, inside));
  Eigen::VectorXd outside(4);
  outside << -0.25, 0.5, 1.25, 1e15;
  EXPECT_TRUE(repair_into_unit_box(outside));
  Eigen::VectorXd expected(4);
  expected << 0.0, 0.5, 1.0, 1.0;
  EXPECT_TRUE(same(outside, expected));
}

TEST(Cmaes, FirstSampleIsMeanPlusSigmaTimesStreamNormals) {
  for (bool separable : {false, true}) {
    const int n = 7;
    const Eigen::VectorXd mean = initial_mean(n, 3);
    const Cmaes cmaes(n, CmaesConfig{12, 0.2, separable}, mean);
    RandomStream stream(11, 2, 5, 4, Purpose::kSample);
    Eigen::VectorXd expected(n);
    for (int i = 0; i < n; ++i) expected(i) = mean(i) + 0.2 * stream.normal();
    EXPECT_TRUE(same(cmaes.sample(11, 2, 5, 4), expected)) << separable;
  }
}

TEST(Cmaes, SamplingIsDeterministic) {
  for (bool separable : {false, true}) {
    const int n = 6;
    Cmaes cmaes(n, CmaesConfig{cmaes_default_lambda(n), 0.3, separable}, initial_mean(n, 1));
    for (std::uint64_t g = 0; g < 5; ++g) sphere_generation(cmaes, 1, g);
    const Cmaes copy = cmaes;
    const Eigen::VectorXd y = cmaes.sample(7, 1, 5, 2);
    EXPECT_TRUE(same(cmaes.sample(7, 1, 5, 2), y));
    EXPECT_TRUE(same(copy.sample(7, 1, 5, 2), y));
    // Every part of the key matters.
    EXPECT_FALSE(same(cmaes.sample(8, 1, 5, 2), y));
    EXPECT_FALSE(same(cmaes.sample(7, 0, 5, 2), y));
    EXPECT_FALSE(same(cmaes.sample(7, 1, 6, 2), y));
    EXPECT_FALSE(same(cmaes.sample(7, 1, 5, 3), y));
  }
}

// The evaluation bounds are about 1.3 times the medians measured (sphere 1580, Rosenbrock 6240
// with seed 5 caught in the local minimum near (-1, 1, ..., 1), sep-CMA-ES sphere 2520).
TEST(Cmaes, SolvesSphere10) {
  const Runs runs = five_runs(FunctionKind::kSphere, 10, false, 20000);
  EXPECT_EQ(runs.failures, 0);
  EXPECT_LE(runs.median, 2050);
}

TEST(Cmaes, SolvesRosenbrock10) {
  // Small populations end in Rosenbrock's local minimum in one run in five to ten (two of these
  // five; one of the peer check's ten).
  const Runs runs = five_runs(FunctionKind::kRosenbrock, 10, false, 20000);
  EXPECT_LE(runs.failures, 2);
  EXPECT_LE(runs.median, 9000);
}

TEST(Cmaes, SeparableSolvesSphere20) {
  const Runs runs = five_runs(FunctionKind::kSphere, 20, true, 20000);
  EXPECT_EQ(runs.failures, 0);
  EXPECT_LE(runs.median, 3300);
}

// A damaged state is refused with an InputError naming the damage, never an abort: each value
// of a valid state of a full and a separable search replaced by what no search can hold.
TEST(Cmaes, FromStateRefusesWhatNoSearchCanHold) {
  for (bool separable : {false, true}) {
    SCOPED_TRACE(separable ? "separable" : "full");
    const int n = 4;
    const CmaesConfig config{8, 0.3, separable};
    Cmaes search(n, config, initial_mean(n, 3));
    for (std::uint64_t g = 0; g < 5; ++g) {
      std::vector<Eigen::VectorXd> genotypes;
      std::vector<double> fitness;
      for (std::uint64_t k = 0; k < 8; ++k) {
        genotypes.push_back(search.sample(3, 0, g, k));
        fitness.push_back(-genotypes.back().squaredNorm());
      }
      search.update(genotypes, fitness, std::vector<bool>(8, false));
    }
    const std::vector<double> valid = search.state();
    EXPECT_EQ(Cmaes::from_state(n, config, valid).state(), valid);
    const std::size_t c0 = 3 * n + 1;  // C's first entry (C_00)
    const std::size_t count = valid.size() - 1;
    struct Damage {
      std::size_t at;
      double value;
      const char* message;
    };
    std::vector<Damage> damages = {
        {0, kNaN, "its mean is not finite"},
        {n, 0.0, "its step size is 0, not a positive number"},
        {n, kInf, "its step size is inf, not a positive number"},
        {n + 1, kNaN, "its evolution paths are not finite"},
        {c0, kInf, "its covariance is not finite"},
        {c0, -1.0, "its covariance has a variance that is not positive"},
        {count, -1.0, "its update count is -1, not a count"},
        {count, 2.5, "its update count is 2.5, not a count"},
    };
    if (!separable) damages.push_back({c0 + 1, 1e6, "its covariance is not positive definite"});
    for (const Damage& d : damages) {
      std::vector<double> state = valid;
      state[d.at] = d.value;
      const std::string error = testing::error_of([&] { Cmaes::from_state(n, config, state); });
      EXPECT_NE(error.find(cat("not a CMA-ES state: ", d.message)), std::string::npos)
          << d.at << ": " << error;
    }
  }
}

TEST(Cmaes, StateResumesBitwise) {
  for (bool separable : {false, true}) {
    const int n = 10;
    const CmaesConfig config{cmaes_default_lambda(n), 0.3, separable};
    const auto lambda = static_cast<std::size_t>(config.lambda);
    Cmaes original(n, config, initial_mean(n, 4));
    std::vector<Cmaes> restored;
    for (std::uint64_t g = 0; g < 30; ++g) {
      if (g == 15) {
        const std::vector<double> state = original.state();
        EXPECT_EQ(state.size(), 3 * 10 + 2 + (separable ? 10 : 55));
        EXPECT_EQ(Cmaes::state_size(n, config), state.size());
        restored.push_back(Cmaes::from_state(n, config, state));
        EXPECT_EQ(restored[0].state(), state);
        EXPECT_EQ(restored[0].updates(), 15);
      }
      // Rosenbrock, so that C becomes far from diagonal.
      std::vector<Eigen::VectorXd> genotypes(lambda);
      std::vector<double> fitness(lambda);
      for (std::size_t k = 0; k < lambda; ++k) {
        genotypes[k] = original.sample(4, 0, g, k);
        if (!restored.empty()) {
          EXPECT_TRUE(same(restored[0].sample(4, 0, g, k), genotypes[k])) << g << " " << k;
        }
        fitness[k] = -function_value(FunctionKind::kRosenbrock,
                                     phenotype(FunctionKind::kRosenbrock, genotypes[k]));
      }
      const std::vector<bool> injected(lambda, false);
      original.update(genotypes, fitness, injected);
      if (!restored.empty()) restored[0].update(genotypes, fitness, injected);
    }
    ASSERT_EQ(restored.size(), 1u);
    EXPECT_EQ(restored[0].state(), original.state());
    EXPECT_EQ(original.updates(), 30);
  }
}

TEST(Cmaes, NaNFitnessRanksWorst) {
  const int n = 5;
  const CmaesConfig config{8, 0.3, false};
  Cmaes with_nan(n, config, initial_mean(n, 2));
  Cmaes with_minus_inf = with_nan;
  std::vector<Eigen::VectorXd> genotypes;
  std::vector<double> fitness;
  for (std::uint64_t k = 0; k < 8; ++k) {
    genotypes.push_back(with_nan.sample(2, 0, 0, k));
    fitness.push_back(-static_cast<double>(k % 3));  // ties, kept in index order
  }
  fitness[0] = kNaN;
  fitness[4] = kNaN;
  with_nan.update(genotypes, fitness, std::vector<bool>(8, false));
  fitness[0] = -kInf;
  fitness[4] = -kInf;
  with_minus_inf.update(genotypes, fitness, std::vector<bool>(8, false));
  EXPECT_EQ(with_nan.state(), with_minus_inf.state());
}

TEST(Cmaes, InjectedFarAwaySolutionIsClipped) {
  const int n = 10;
  const CmaesConfig config{cmaes_default_lambda(n), 0.3, false};
  const auto lambda = static_cast<std::size_t>(config.lambda);
  Cmaes cmaes(n, config, initial_mean(n, 5));
  for (std::uint64_t g = 0; g < 10; ++g) sphere_generation(cmaes, 5, g);
  const double sigma = cmaes.sigma();
  const Eigen::VectorXd mean = cmaes.mean();

  // A migrant 1e6 sigma away in every coordinate, and the best of its generation.
  std::vector<Eigen::VectorXd> genotypes(lambda);
  std::vector<double> fitness(lambda);
  std::vector<bool> injected(lambda, false);
  for (std::size_t k = 0; k < lambda; ++k) {
    genotypes[k] = cmaes.sample(5, 0, 10, k);
    fitness[k] = -static_cast<double>(k);
  }
  genotypes[0] = mean + Eigen::VectorXd::Constant(n, 1e6 * sigma);
  injected[0] = true;
  cmaes.update(genotypes, fitness, injected);
  // Its clipped step has Mahalanobis length sqrt(n) + 2n/(n+2) < 5, weight < 1: the mean moves
  // by a few sigma at most (the eigenvalues of C are of order 1 here), sigma barely changes.
  EXPECT_LT((cmaes.mean() - mean).norm(), 10.0 * sigma);
  EXPECT_LT(cmaes.sigma(), 1.5 * sigma);
  EXPECT_GT(cmaes.sigma(), sigma / 1.5);
}

TEST(Cmaes, InjectionRuleLeavesShortStepsAlone) {
  // From the initial state (C = I) a step of Mahalanobis length 2 is below the clip length, so
  // marking it injected changes nothing.
  const int n = 4;
  const CmaesConfig config{6, 0.3, false};
  Cmaes plain(n, config, initial_mean(n, 6));
  Cmaes marked = plain;
  std::vector<Eigen::VectorXd> genotypes;
  std::vector<double> fitness;
  for (std::uint64_t k = 0; k < 6; ++k) {
    genotypes.push_back(plain.sample(6, 0, 0, k));
    fitness.push_back(-static_cast<double>(k));
  }
  genotypes[0] = plain.mean() + Eigen::VectorXd::Constant(n, 0.3);  // y = (1, 1, 1, 1)
  std::vector<bool> injected(6, false);
  plain.update(genotypes, fitness, injected);
  injected[0] = true;
  marked.update(genotypes, fitness, injected);
  EXPECT_EQ(plain.state(), marked.state());
}

TEST(Cmaes, HSigmaStallsTheCovariancePathAfterLongSteps) {
  // Every genotype is the same step of Mahalanobis length `length` from the mean (C = I): y_w has
  // that length, and after the first update ||p_sigma|| / sqrt(1 - (1 - c_sigma)^2) is
  // sqrt(mu_eff) * length = 1.78 * length for lambda = 10, against the threshold
  // (1.4 + 2 / 11) E||N(0, I)|| = 4.9 for n = 10. p_c (state entries 2n + 1 .. 3n) stays 0 iff
  // h_sigma is 0. The long steps are injected and clipped to length sqrt(10) + 20/12 = 4.8.
  const int n = 10;
  const CmaesConfig config{10, 0.3, false};
  for (double length : {1.0, 100.0}) {
    Cmaes cmaes(n, config, Eigen::VectorXd::Constant(n, 0.5));
    Eigen::VectorXd step = Eigen::VectorXd::Zero(n);
    step(0) = length * 0.3;
    const std::vector<Eigen::VectorXd> genotypes(10, cmaes.mean() + step);
    std::vector<double> fitness(10, 0.0);
    cmaes.update(genotypes, fitness, std::vector<bool>(10, true));
    const std::vector<double> state = cmaes.state();
    const bool p_c_is_zero = std::all_of(state.begin() + 2 * n + 1, state.begin() + 3 * n + 1,
                                         [](double v) { return v == 0.0; });
    EXPECT_EQ(p_c_is_zero, length > 10.0) << length;
  }
}

}  // namespace
}  // namespace evowalk
