#include "gaussian_process.hpp"

#include <algorithm>
#include <cmath>

#include "check.hpp"

namespace evowalk {

double matern52(double distance, const GpSettings& s) {
  const double r = std::sqrt(5.0) * distance / s.length;
  return s.variance * (1 + r + r * r / 3) * std::exp(-r);
}

GaussianProcess::GaussianProcess(int dimensions, const GpSettings& settings)
    : dimensions_(dimensions), settings_(settings) {
  EVOWALK_CHECK(dimensions > 0 && settings.length > 0 && settings.variance > 0 &&
                settings.noise > 0);
}

double GaussianProcess::distance(std::span<const double> a, int observation) const {
  double sum = 0;
  for (int j = 0; j < dimensions_; ++j) {
    const double d = a[j] - points_[static_cast<std::size_t>(observation * dimensions_ + j)];
    sum += d * d;
  }
  return std::sqrt(sum);
}

void GaussianProcess::observe(std::span<const double> point, double prior, double value) {
  EVOWALK_CHECK(std::ssize(point) == dimensions_);
  points_.insert(points_.end(), point.begin(), point.end());
  residuals_.push_back(value - prior);
  // K again from scratch: a few dozen observations at most, and no update that rounds
  // differently from a fresh factorisation.
  const int n = observations();
  Eigen::MatrixXd k(n, n);
  for (int a = 0; a < n; ++a) {
    const std::span<const double> pa(points_.data() + a * dimensions_, dimensions_);
    for (int b = 0; b <= a; ++b) k(a, b) = k(b, a) = matern52(distance(pa, b), settings_);
    k(a, a) += settings_.noise;
  }
  Eigen::LLT<Eigen::MatrixXd> llt(k);
  EVOWALK_CHECK(llt.info() == Eigen::Success);  // K is positive definite: the noise sees to it
  lower_ = llt.matrixL();
  const Eigen::Map<const Eigen::VectorXd> r(residuals_.data(), n);
  weights_ = llt.solve(r);
}

GaussianProcess::Prediction GaussianProcess::predict(std::span<const double> point,
                                                     double prior) const {
  EVOWALK_CHECK(std::ssize(point) == dimensions_);
  const int n = observations();
  if (n == 0) return {prior, std::sqrt(settings_.variance)};
  Eigen::VectorXd k(n);
  for (int b = 0; b < n; ++b) k(b) = matern52(distance(point, b), settings_);
  const Eigen::VectorXd v = lower_.triangularView<Eigen::Lower>().solve(k);
  const double variance = std::max(0.0, settings_.variance - v.squaredNorm());
  return {prior + k.dot(weights_), std::sqrt(variance)};
}

}  // namespace evowalk
