#include "problem.hpp"

#include <array>
#include <cstddef>
#include <utility>

#include "check.hpp"
#include "function_problem.hpp"
#include "walker_problem.hpp"

namespace evowalk {
namespace {

// One problem per benchmark function, in the order of kFunctions.
template <std::size_t... k>
std::array<FunctionProblem, sizeof...(k)> function_problems(std::index_sequence<k...>) {
  return {FunctionProblem(kFunctions[k].value)...};
}

}  // namespace

const Problem& problem_of(const TaskConfig& task) {
  static const WalkerProblem walker;
  static const std::array<FunctionProblem, kFunctions.size()> functions =
      function_problems(std::make_index_sequence<kFunctions.size()>());
  if (!task.function) return walker;
  const auto k = static_cast<std::size_t>(*task.function);
  EVOWALK_CHECK(k < functions.size());
  return functions[k];
}

}  // namespace evowalk
