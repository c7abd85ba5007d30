#include "functions.hpp"

#include <cmath>
#include <cstddef>
#include <numbers>

#include "check.hpp"

namespace evowalk {
namespace benchmark {

double sphere(std::span<const double> x) {
  double sum = 0.0;
  for (double v : x) sum += v * v;
  return sum;
}

double rosenbrock(std::span<const double> x) {
  double sum = 0.0;
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    const double valley = x[i + 1] - x[i] * x[i];
    const double along = 1.0 - x[i];
    sum += 100.0 * valley * valley + along * along;
  }
  return sum;
}

// Written as a sum of non-negative terms so that the optimum is exactly 0.
double rastrigin(std::span<const double> x) {
  double sum = 0.0;
  for (double v : x) sum += v * v + 10.0 * (1.0 - std::cos(2.0 * std::numbers::pi * v));
  return sum;
}

// Grouped as two non-negative terms so that the optimum is exactly 0.
double ackley(std::span<const double> x) {
  const auto n = static_cast<double>(x.size());
  double squares = 0.0;
  double cosines = 0.0;
  for (double v : x) {
    squares += v * v;
    cosines += std::cos(2.0 * std::numbers::pi * v);
  }
  return 20.0 * (1.0 - std::exp(-0.2 * std::sqrt(squares / n))) +
         (std::numbers::e - std::exp(cosines / n));
}

double ellipsoid(std::span<const double> x) {
  const std::size_t n = x.size();
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double exponent = n == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(n - 1);
    sum += std::pow(1e6, exponent) * x[i] * x[i];
  }
  return sum;
}

namespace {
constexpr double kShift = 5.12 * 0.4;     // pyribs' optimum
constexpr double kWorst = 5.12 + kShift;  // the farthest coordinate of [-5.12, 5.12] from it
}  // namespace

double linear_projection_sphere(std::span<const double> x) {
  double sum = 0.0;
  for (double v : x) sum += (v - kShift) * (v - kShift);
  return 100.0 * sum / (static_cast<double>(x.size()) * kWorst * kWorst);
}

void linear_projection_measures(std::span<const double> x, std::span<double> out) {
  const std::size_t half = x.size() / 2;
  out[0] = out[1] = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double v = std::abs(x[i]) > 5.12 ? 5.12 / x[i] : x[i];
    out[i < half ? 0 : 1] += v;
  }
}

}  // namespace benchmark

const BenchmarkFunction& benchmark_function(FunctionKind kind) {
  const auto k = static_cast<std::size_t>(kind);
  EVOWALK_CHECK(k < kFunctions.size());
  return kFunctions[k];
}

const char* function_kind_name(FunctionKind kind) { return name_of(kFunctionKindNames, kind); }

std::optional<FunctionKind> parse_function_kind(std::string_view name) {
  return parse_name(kFunctionKindNames, name);
}

int function_min_dimension(FunctionKind kind) { return benchmark_function(kind).min_dimension; }

std::pair<double, double> function_bounds(FunctionKind kind) {
  const BenchmarkFunction& f = benchmark_function(kind);
  return {f.lower, f.upper};
}

double function_value(FunctionKind kind, std::span<const double> x) {
  const BenchmarkFunction& f = benchmark_function(kind);
  EVOWALK_CHECK(std::ssize(x) >= f.min_dimension);
  for (double v : x) EVOWALK_CHECK(std::isfinite(v));
  return f.formula(x);
}

}  // namespace evowalk
