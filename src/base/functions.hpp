#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>
#include <utility>

#include "names.hpp"

namespace evowalk {

// Benchmark functions for testing optimizers without physics. Each is to be minimized, has the
// optimum value 0 and is defined on every dimension n >= 1 (Rosenbrock: n >= 2).
enum class FunctionKind {
  kSphere,      // sum x_i^2; optimum at 0
  kRosenbrock,  // sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2; optimum at (1, ..., 1)
  kRastrigin,   // sum x_i^2 + 10 (1 - cos(2 pi x_i)); optimum at 0, a local one at every integer
  kAckley,      // 20 (1 - exp(-0.2 rms(x))) + e - exp(mean cos(2 pi x_i)); optimum at 0
  kEllipsoid,   // sum 10^(6 i / (n - 1)) x_i^2 (condition number 1e6); optimum at 0
  // pyribs' sphere with linear-projection measures (its examples/sphere.py): 100 sum (x_i -
  // 2.048)^2 / (n 7.168^2), so that 100 - f is pyribs' objective; optimum at 2.048
  kLinearProjectionSphere,
};

// The most measures a benchmark function reports (behaviour descriptors for quality-diversity
// methods, beside its value).
inline constexpr int kMaxFunctionMeasures = 2;

// The formulas (functions.cpp), each of x of at least its minimum dimension.
namespace benchmark {
double sphere(std::span<const double> x);
double rosenbrock(std::span<const double> x);
double rastrigin(std::span<const double> x);
double ackley(std::span<const double> x);
double ellipsoid(std::span<const double> x);
double linear_projection_sphere(std::span<const double> x);
// Its two measures: the sums of the first and of the second half of x, each coordinate outside
// [-5.12, 5.12] taken as 5.12 / x_i (pyribs' clipping).
void linear_projection_measures(std::span<const double> x, std::span<double> out);
}  // namespace benchmark

// One benchmark function: its kind, its name in job files (`[task] kind`), the smallest dimension
// it is defined for, the conventional search box [lower, upper] of every coordinate, its
// formula, the coordinate of its optimum (the same in every dimension) and the measures it
// reports (none but for the linear-projection sphere). The boxes: [-5, 5] for sphere and
// ellipsoid (as in the BBOB suite), [-5, 10] for Rosenbrock, [-5.12, 5.12] for Rastrigin and
// [-32.768, 32.768] for Ackley (the last three as in the Virtual Library of Simulation
// Experiments of Surjanovic & Bingham); [-100, 100] for the linear-projection sphere, whose
// search pyribs leaves unbounded, so wide that a search of steps 0.5 near the optimum never
// meets it.
struct BenchmarkFunction {
  FunctionKind value;
  const char* name;
  int min_dimension;
  double lower;
  double upper;
  double (*formula)(std::span<const double> x);
  double optimum = 0;
  int measures = 0;
  void (*measure)(std::span<const double> x, std::span<double> out) = nullptr;
};

// Every benchmark function, in value order: a new one is its kind, its formula and a line here.
inline constexpr std::array<BenchmarkFunction, 6> kFunctions = {{
    {FunctionKind::kSphere, "sphere", 1, -5.0, 5.0, benchmark::sphere},
    {FunctionKind::kRosenbrock, "rosenbrock", 2, -5.0, 10.0, benchmark::rosenbrock, 1.0},
    {FunctionKind::kRastrigin, "rastrigin", 1, -5.12, 5.12, benchmark::rastrigin},
    {FunctionKind::kAckley, "ackley", 1, -32.768, 32.768, benchmark::ackley},
    {FunctionKind::kEllipsoid, "ellipsoid", 1, -5.0, 5.0, benchmark::ellipsoid},
    {FunctionKind::kLinearProjectionSphere, "lp_sphere", 2, -100.0, 100.0,
     benchmark::linear_projection_sphere, 2.048, 2, benchmark::linear_projection_measures},
}};
static_assert(in_value_order(kFunctions));

// The names of kFunctions, as job files spell them.
inline constexpr std::array<Named<FunctionKind>, kFunctions.size()> kFunctionKindNames =
    named_entries(kFunctions);
// Every kind, in declaration order.
inline constexpr std::array<FunctionKind, kFunctions.size()> kFunctionKinds =
    values_of(kFunctionKindNames);

// The table's entry of `kind`.
const BenchmarkFunction& benchmark_function(FunctionKind kind);

// "sphere", "rosenbrock", "rastrigin", "ackley", "ellipsoid" or "lp_sphere", as job files spell
// them.
const char* function_kind_name(FunctionKind kind);
// The kind of that name, or nullopt if there is none.
std::optional<FunctionKind> parse_function_kind(std::string_view name);

// The smallest dimension the function is defined for: 2 for Rosenbrock, else 1.
int function_min_dimension(FunctionKind kind);

// The conventional search box [lower, upper] of every coordinate (kFunctions).
std::pair<double, double> function_bounds(FunctionKind kind);

// f(x) for x of at least function_min_dimension(kind) finite coordinates (aborts otherwise).
double function_value(FunctionKind kind, std::span<const double> x);
inline double function_value(FunctionKind kind, const Eigen::VectorXd& x) {
  return function_value(kind, std::span<const double>(x.data(), x.size()));
}

}  // namespace evowalk
