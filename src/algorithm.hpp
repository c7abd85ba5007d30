#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "cmaes.hpp"
#include "ga.hpp"
#include "genome.hpp"

// The seam between the run loop and the search methods. Each island runs one Algorithm: it
// makes generation 0, then each generation from the evaluated one before it (migrants
// included), and everything it carries from one generation to the next besides that population
// is its state, which the log stores every generation so that a run resumes bit for bit.
namespace evowalk {

// The search method of an island (`[algorithm] kind`, or one entry of `algorithm.islands`).
enum class AlgorithmKind { kGa, kRandomSearch, kCmaes };

// Its name as job files spell it: "ga", "random_search" or "cmaes".
const char* algorithm_kind_name(AlgorithmKind kind);
// The kind called `name`, or nullopt.
std::optional<AlgorithmKind> parse_algorithm_kind(std::string_view name);
// Every name, in registry order (for job-file errors).
std::vector<std::string_view> algorithm_kind_names();

// What an island's algorithm is made from: the problem, the settings of every method (each
// reads its own) and the stream key.
struct AlgorithmContext {
  const GeneSpec& genes;
  const GaConfig& ga;        // population, elitism and the GA's operators
  const CmaesConfig& cmaes;  // the `[cmaes]` table; lambda is ga.population
  std::uint64_t seed;
  std::uint64_t island;
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;

  // Generation 0: ga.population individuals, fitness NaN.
  virtual Population initial() = 0;

  // Generation `generation` (>= 1) from the evaluated generation before it, as logged (migrants
  // included, origin kMigrant). Elites (origin kElite, parents {row, -1}) are evaluated again only
  // if the evaluator decides so; they carry their fitness.
  virtual Population next(const Population& evaluated, std::int64_t generation) = 0;

  // Doubles of state the log stores with each generation, a fixed number per algorithm and job
  // (0: none, as for the GA, whose next generation depends on the population alone).
  virtual int state_size() const { return 0; }

  // The state next() will start from for the generation last made: logged with that generation,
  // it is what restore() needs to continue from it.
  virtual std::vector<double> state() const { return {}; }

  // Continues from a logged state (state_size() values): next() on the generation it was logged
  // with then gives the bits an uninterrupted run gives.
  virtual void restore(std::span<const double> state) { (void)state; }
};

// The algorithm of `kind` for one island.
std::unique_ptr<Algorithm> make_algorithm(AlgorithmKind kind, const AlgorithmContext& context);

}  // namespace evowalk
