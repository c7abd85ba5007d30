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
};

// The formulas (functions.cpp), each of x of at least its minimum dimension.
namespace benchmark {
double sphere(std::span<const double> x);
double rosenbrock(std::span<const double> x);
double rastrigin(std::span<const double> x);
double ackley(std::span<const double> x);
double ellipsoid(std::span<const double> x);
}  // namespace benchmark

// One benchmark function: its kind, its name in job files (`[task] kind`), the smallest dimension
// it is defined for, the conventional search box [lower, upper] of every coordinate and its
// formula. The boxes: [-5, 5] for sphere and ellipsoid (as in the BBOB suite), [-5, 10] for
// Rosenbrock, [-5.12, 5.12] for Rastrigin and [-32.768, 32.768] for Ackley (the last three as in
// the Virtual Library of Simulation Experiments of Surjanovic & Bingham).
struct BenchmarkFunction {
  FunctionKind value;
  const char* name;
  int min_dimension;
  double lower;
  double upper;
  double (*formula)(std::span<const double> x);
};

// Every benchmark function, in value order: a new one is its kind, its formula and a line here.
inline constexpr std::array<BenchmarkFunction, 5> kFunctions = {{
    {FunctionKind::kSphere, "sphere", 1, -5.0, 5.0, benchmark::sphere},
    {FunctionKind::kRosenbrock, "rosenbrock", 2, -5.0, 10.0, benchmark::rosenbrock},
    {FunctionKind::kRastrigin, "rastrigin", 1, -5.12, 5.12, benchmark::rastrigin},
    {FunctionKind::kAckley, "ackley", 1, -32.768, 32.768, benchmark::ackley},
    {FunctionKind::kEllipsoid, "ellipsoid", 1, -5.0, 5.0, benchmark::ellipsoid},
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

// "sphere", "rosenbrock", "rastrigin", "ackley" or "ellipsoid", as job files spell them.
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
