// Peer check of evowalk's CMA-ES (src/evolution/cmaes.hpp) against pagmo2's cmaes: the number of
// function evaluations until the best value found so far is at most 1e-8, on 10-D sphere and 10-D
// Rosenbrock, seeds 1..10, lambda = 4 + floor(3 ln n) = 10 for both, at most 200000 evaluations.
//
// Both start from the same distribution:
// - Mean: the point x0 = lower + u * (upper - lower) of the function's box, u uniform from
//   RandomStream(seed, 0, 0, 0, Purpose::kInitial). pagmo takes its initial mean from the best of
//   its population, so its population is lambda copies of x0 with f(x0) given (push_back with a
//   fitness does not evaluate, so these copies cost nothing, and neither do ours).
// - Step size: pagmo starts with C = diag((upper - lower)^2), so its sigma0 is in units of the
//   box width, as is ours in the normalized space; both use sigma0 = 0.3 (CmaesConfig's default).
// pagmo runs with memory = true and gen = 1 per evolve call, so its state carries over and the
// target is checked after every generation, as it is for ours; its ftol and xtol stopping rules
// are off (0), and force_bounds is off (its default), so pagmo evaluates f outside the box.
// Ours repairs a sample y into the unit box (repair_into_unit_box), evaluates
// x = lower + y * (upper - lower) and passes the repaired y to the update, injected if it was
// repaired, as the runner's CMA-ES islands do. Evaluations are counted in whole generations on both
// sides (pagmo: the problem's fevals).
//
// What still differs: pagmo follows Hansen's 2006 review (h_sigma from ||p_sigma||^2, sigma's
// growth capped at exp(0.6) per generation, eigendecomposition only every
// lambda / (c_1 + c_mu) / n / 10 evaluations, which for n = 10 is every generation), ours the 2016
// tutorial; and pagmo evaluates f outside the box, where ours repairs samples into it.
//
// Output: per function, the median and interquartile range of the evaluations over the seeds,
// with a run that missed the target counted as needing more than the cap ("fail" where such a
// run decides the statistic), the ratio of the medians, and the failures of each side.
//
// Built by CMake as evowalk-peer-cmaes where libpagmo-dev is installed (Debian 12):
//   cmake --build --preset test --target evowalk-peer-cmaes && build/test/evowalk-peer-cmaes

#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "cmaes.hpp"
#include "functions.hpp"
#include "random.hpp"

namespace {

using evowalk::FunctionKind;

constexpr int kDimension = 10;
constexpr double kTarget = 1e-8;
constexpr long kMaxEvaluations = 200000;
constexpr std::uint64_t kSeeds = 10;
constexpr double kSigma0 = 0.3;
// Evaluations of a run that missed the target: more than any run that reached it.
constexpr double kFailed = std::numeric_limits<double>::infinity();

// An evowalk benchmark function as a pagmo problem on the function's box.
struct PagmoFunction {
  FunctionKind kind = FunctionKind::kSphere;
  int dimension = kDimension;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    return {evowalk::function_value(kind, x)};
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    const auto [lower, upper] = evowalk::function_bounds(kind);
    const auto n = static_cast<std::size_t>(dimension);
    return {pagmo::vector_double(n, lower), pagmo::vector_double(n, upper)};
  }
};

// The common initial mean x0 in the function's box.
Eigen::VectorXd initial_point(FunctionKind kind, std::uint64_t seed) {
  const auto [lower, upper] = evowalk::function_bounds(kind);
  evowalk::RandomStream stream(seed, 0, 0, 0, evowalk::Purpose::kInitial);
  Eigen::VectorXd x(kDimension);
  for (int i = 0; i < kDimension; ++i) x(i) = lower + stream.uniform() * (upper - lower);
  return x;
}

// Evaluations until evowalk's CMA-ES reaches the target, or kFailed.
double ours(FunctionKind kind, std::uint64_t seed) {
  const auto [lower, upper] = evowalk::function_bounds(kind);
  const double width = upper - lower;
  const evowalk::CmaesConfig config{evowalk::cmaes_default_lambda(kDimension), kSigma0, false};
  const auto lambda = static_cast<std::size_t>(config.lambda);
  const Eigen::VectorXd x0 = initial_point(kind, seed);
  evowalk::Cmaes cmaes(kDimension, config, (x0.array() - lower) / width);
  std::vector<Eigen::VectorXd> genotypes(lambda);
  std::vector<double> fitness(lambda);
  std::vector<bool> injected(lambda, false);
  Eigen::VectorXd x(kDimension);
  long evaluations = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::uint64_t generation = 0; evaluations < kMaxEvaluations; ++generation) {
    for (std::size_t k = 0; k < lambda; ++k) {
      genotypes[k] = cmaes.sample(seed, 0, generation, k);
      injected[k] = evowalk::repair_into_unit_box(genotypes[k]);
      for (int i = 0; i < kDimension; ++i) x(i) = lower + genotypes[k](i) * width;
      const double f = evowalk::function_value(kind, x);
      best = std::min(best, f);
      fitness[k] = -f;
    }
    evaluations += config.lambda;
    if (best <= kTarget) return static_cast<double>(evaluations);
    cmaes.update(genotypes, fitness, injected);
  }
  return kFailed;
}

// Evaluations until pagmo's cmaes reaches the target, or kFailed.
double pagmos(FunctionKind kind, std::uint64_t seed) {
  const int lambda = evowalk::cmaes_default_lambda(kDimension);
  pagmo::population population{pagmo::problem{PagmoFunction{kind, kDimension}}};
  const Eigen::VectorXd x0 = initial_point(kind, seed);
  const pagmo::vector_double start(x0.data(), x0.data() + x0.size());
  const double f0 = evowalk::function_value(kind, x0);
  for (int k = 0; k < lambda; ++k) population.push_back(start, {f0});
  // gen, cc, cs, c1, cmu (-1: pagmo's defaults), sigma0, ftol, xtol, memory, force_bounds, seed.
  const pagmo::cmaes algorithm(1, -1, -1, -1, -1, kSigma0, 0.0, 0.0, true, false,
                               static_cast<unsigned>(seed));
  while (population.get_problem().get_fevals() < static_cast<unsigned long long>(kMaxEvaluations)) {
    population = algorithm.evolve(population);
    if (population.champion_f()[0] <= kTarget) {
      return static_cast<double>(population.get_problem().get_fevals());
    }
  }
  return kFailed;
}

// The p-quantile of sorted values, linearly interpolated (a failure makes it kFailed).
double quantile(const std::vector<double>& sorted, double p) {
  const double at = p * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(at));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  if (sorted[above] == kFailed) return kFailed;
  const double t = at - static_cast<double>(below);
  return sorted[below] + t * (sorted[above] - sorted[below]);
}

std::string number(double evaluations) {
  return evaluations == kFailed ? "fail" : std::to_string(std::lround(evaluations));
}

// "median [q1, q3]" of the runs' evaluations, and the median.
std::pair<std::string, double> summary(std::vector<double> runs) {
  std::sort(runs.begin(), runs.end());
  const double median = quantile(runs, 0.5);
  return {number(median) + " [" + number(quantile(runs, 0.25)) + ", " +
              number(quantile(runs, 0.75)) + "]",
          median};
}

int failures(const std::vector<double>& runs) {
  return static_cast<int>(std::count(runs.begin(), runs.end(), kFailed));
}

}  // namespace

int main() {
  std::printf("n = %d, lambda = %d, sigma0 = %.1f, target f <= %g, seeds 1..%d, cap %ld evals\n",
              kDimension, evowalk::cmaes_default_lambda(kDimension), kSigma0, kTarget,
              static_cast<int>(kSeeds), kMaxEvaluations);
  std::printf("%-12s %-28s %-28s %-7s %s\n", "function", "ours median [IQR]", "pagmo median [IQR]",
              "ratio", "failures ours/pagmo");
  for (FunctionKind kind : {FunctionKind::kSphere, FunctionKind::kRosenbrock}) {
    std::vector<double> our_runs;
    std::vector<double> pagmo_runs;
    for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
      our_runs.push_back(ours(kind, seed));
      pagmo_runs.push_back(pagmos(kind, seed));
    }
    const auto [our_text, our_median] = summary(our_runs);
    const auto [pagmo_text, pagmo_median] = summary(pagmo_runs);
    const std::string ratio = our_median == kFailed || pagmo_median == kFailed
                                  ? "-"
                                  : std::to_string(our_median / pagmo_median).substr(0, 5);
    std::printf("%-12s %-28s %-28s %-7s %d/%d\n", evowalk::function_kind_name(kind),
                our_text.c_str(), pagmo_text.c_str(), ratio.c_str(), failures(our_runs),
                failures(pagmo_runs));
  }
  return 0;
}
