#pragma once

#include <memory>

#include "fields.hpp"

// The (1+lambda)-ES with the 1/5th success rule (Rechenberg 1973; Schwefel 1981; in the form of
// Kern et al., "Learning probability distributions in continuous evolutionary algorithms",
// Natural Computing 3, 2004): one parent, lambda offspring drawn around it from an isotropic
// normal of step size sigma, the best of parent and offspring the next parent, and sigma grown
// while more than a fifth of the offspring beat the parent, shrunk while fewer do. It searches
// the unit box of the genes, as CMA-ES does.
namespace evowalk {

// The `[one_plus_lambda]` table.
struct OnePlusLambdaConfig {
  double sigma0 = 0.3;  // the initial step size, as a fraction of every gene's range
  // sigma <- sigma exp((p_s - 1/5) / (damping (1 - 1/5))) after each generation, p_s the share
  // of offspring fitter than the parent; 0 takes 1 + n / 2 for n genes.
  double damping = 0;
  bool operator==(const OnePlusLambdaConfig&) const = default;
};

void fields(const OnePlusLambdaConfig&, auto&& visit) {
  visit("sigma0", &OnePlusLambdaConfig::sigma0, 1e-6, 10);
  visit("damping", &OnePlusLambdaConfig::damping, 0, 1e6);
}

class Algorithm;
struct AlgorithmContext;

// An island of population P runs it with lambda = P - 1: slot 0 of every generation after the
// first is the parent (origin kElite, its fitness carried), slots 1..lambda its offspring, p
// drawn from RandomStream(seed, island, generation, p, kSample), repaired into the box and
// decoded. Generation 0 is random_population's; the first parent is its fittest (ties to the
// lower index). Every evaluated individual, migrants included, may become the parent; the
// parent (genotype, fitness, its index) and sigma are the state the log keeps.
struct OnePlusLambdaPlugin {
  static constexpr const char* kName = "one_plus_lambda";
  using Config = OnePlusLambdaConfig;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context,
                                         const OnePlusLambdaConfig& config);
};

}  // namespace evowalk
