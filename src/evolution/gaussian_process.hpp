#pragma once

#include <span>
#include <vector>

#include <Eigen/Dense>

// Gaussian-process regression with a Matern 5/2 kernel and a prior mean given at each point, as
// Intelligent Trial and Error models a damaged robot's performance over its behaviour map
// (Cully et al., "Robots that can adapt like animals", 2015): the map's fitness is the prior,
// and each trial on the damaged robot corrects the prediction around the behaviour it tried.
namespace evowalk {

struct GpSettings {
  // rho, in units of the (normalised) descriptor space; Cully et al. use 0.4 over six duty
  // factors, docs/results.md tunes 0.2 for a map over the quadruped's four
  double length = 0.2;
  double variance = 1.0;  // the kernel's value at distance 0
  double noise = 1e-3;    // variance of an observation's noise
  bool operator==(const GpSettings&) const = default;
};

// k(d) = variance (1 + sqrt(5) d / rho + 5 d^2 / (3 rho^2)) exp(-sqrt(5) d / rho).
double matern52(double distance, const GpSettings& settings);

// The posterior of a Gaussian process after observations at points of `dimensions`
// coordinates: mean(x) = prior(x) + k(x, X) K^-1 (y - prior(X)), variance(x) = k(x, x) -
// k(x, X) K^-1 k(X, x), with K = k(X, X) + noise I. The same observations in the same order give
// the same bits (no threads, no order-dependent sums).
class GaussianProcess {
 public:
  GaussianProcess(int dimensions, const GpSettings& settings);

  // Adds an observation `value` at `point`, whose prior mean is `prior`.
  void observe(std::span<const double> point, double prior, double value);

  struct Prediction {
    double mean = 0;
    double sd = 0;  // of the process, not of an observation (no noise)
  };
  Prediction predict(std::span<const double> point, double prior) const;

  int observations() const { return static_cast<int>(residuals_.size()); }

 private:
  double distance(std::span<const double> a, int observation) const;

  int dimensions_;
  GpSettings settings_;
  std::vector<double> points_;     // observations x dimensions
  std::vector<double> residuals_;  // value - prior of each observation
  Eigen::MatrixXd lower_;          // the Cholesky factor of K
  Eigen::VectorXd weights_;        // K^-1 residuals
};

}  // namespace evowalk
