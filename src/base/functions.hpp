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

inline constexpr std::array<Named<FunctionKind>, 5> kFunctionKindNames = {{
    {FunctionKind::kSphere, "sphere"},
    {FunctionKind::kRosenbrock, "rosenbrock"},
    {FunctionKind::kRastrigin, "rastrigin"},
    {FunctionKind::kAckley, "ackley"},
    {FunctionKind::kEllipsoid, "ellipsoid"},
}};
// Every kind, in declaration order.
inline constexpr std::array<FunctionKind, 5> kFunctionKinds = values_of(kFunctionKindNames);

// "sphere", "rosenbrock", "rastrigin", "ackley" or "ellipsoid", as job files spell them.
const char* function_kind_name(FunctionKind kind);
// The kind of that name, or nullopt if there is none.
std::optional<FunctionKind> parse_function_kind(std::string_view name);

// The smallest dimension the function is defined for: 2 for Rosenbrock, else 1.
int function_min_dimension(FunctionKind kind);

// The conventional search box [lower, upper] of every coordinate: [-5, 5] for sphere and
// ellipsoid (as in the BBOB suite), [-5, 10] for Rosenbrock, [-5.12, 5.12] for Rastrigin and
// [-32.768, 32.768] for Ackley (the last three as in the Virtual Library of Simulation
// Experiments of Surjanovic & Bingham).
std::pair<double, double> function_bounds(FunctionKind kind);

// f(x) for x of at least function_min_dimension(kind) finite coordinates (aborts otherwise).
double function_value(FunctionKind kind, std::span<const double> x);
inline double function_value(FunctionKind kind, const Eigen::VectorXd& x) {
  return function_value(kind, std::span<const double>(x.data(), x.size()));
}

}  // namespace evowalk
