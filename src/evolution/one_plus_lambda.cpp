#include "one_plus_lambda.hpp"

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "algorithm.hpp"
#include "check.hpp"
#include "cmaes.hpp"
#include "error.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

constexpr double kTargetSuccess = 0.2;

// The state: the parent's genotype (n), its fitness, its index in the generation it was
// evaluated in, and sigma.
class OnePlusLambda final : public Algorithm {
 public:
  OnePlusLambda(const AlgorithmContext& c, const OnePlusLambdaConfig& config)
      : genes_(c.genes),
        population_(c.island_settings.population),
        seed_(c.seed),
        island_(c.island),
        damping_(config.damping > 0 ? config.damping : 1 + genes_.size() / 2.0),
        parent_(Eigen::VectorXd::Zero(genes_.size())),
        sigma_(config.sigma0) {}

  Population initial() override { return random_population(genes_, population_, seed_, island_); }

  // The fittest of `evaluated` (ties to the lower index; NaN never wins) becomes the parent if it
  // beats the parent; after generation 0, sigma follows the share of offspring that beat it.
  void tell(const Population& evaluated, std::span<const Evaluation>,
            std::int64_t generation) override {
    int best = -1;
    int successes = 0;
    for (int p = 0; p < evaluated.size(); ++p) {
      const double f = evaluated.fitness[p];
      if (std::isnan(f)) continue;
      if (best < 0 || f > evaluated.fitness[best]) best = p;
      if (generation > 0 && p > 0 && !(f <= parent_fitness_)) ++successes;
    }
    if (generation > 0) {
      const double share = static_cast<double>(successes) / (population_ - 1);
      sigma_ *= std::exp((share - kTargetSuccess) / (damping_ * (1 - kTargetSuccess)));
    }
    if (best >= 0 && (generation == 0 || !(evaluated.fitness[best] <= parent_fitness_))) {
      parent_ = encode_genome(evaluated.genome(best), genes_);
      parent_fitness_ = evaluated.fitness[best];
      parent_index_ = best;
    }
  }

  Population next(const Population&, std::int64_t generation) override {
    Population pop = make_population(population_, genes_.size());
    pop.set_genome(0, decode_genotype(parent_, genes_));
    pop.fitness[0] = parent_fitness_;
    pop.origin[0] = Origin::kElite;
    pop.parents[0] = {parent_index_, -1};
    for (int p = 1; p < population_; ++p) {
      RandomStream stream(seed_, island_, generation, p, Purpose::kSample);
      Eigen::VectorXd y = parent_;
      for (Eigen::Index k = 0; k < y.size(); ++k) y(k) += sigma_ * stream.normal();
      repair_into_unit_box(y);
      pop.set_genome(p, decode_genotype(y, genes_));
      pop.origin[p] = Origin::kOffspring;
      pop.parents[p] = {parent_index_, -1};
    }
    return pop;
  }

  int state_size() const override { return genes_.size() + 3; }

  std::vector<double> state() const override {
    std::vector<double> s(parent_.begin(), parent_.end());
    s.push_back(parent_fitness_);
    s.push_back(static_cast<double>(parent_index_));
    s.push_back(sigma_);
    return s;
  }

  std::vector<StateField> state_layout() const override {
    return {{"parent", genes_.size()}, {"parent_fitness", 1}, {"parent_index", 1}, {"sigma", 1}};
  }

  void restore(std::span<const double> state, std::int64_t) override {
    EVOWALK_CHECK(std::ssize(state) == state_size());
    const int n = genes_.size();
    for (int k = 0; k < n; ++k) {
      if (!(state[k] >= 0 && state[k] <= 1)) {
        throw InputError(cat("not a (1+lambda)-ES state: the parent's coordinate ", k, " is ",
                             state[k], ", outside the unit box"));
      }
    }
    const double fitness = state[n], index = state[n + 1], sigma = state[n + 2];
    if (std::isinf(fitness) || !(index >= 0 && index < population_ && index == std::floor(index)) ||
        !(std::isfinite(sigma) && sigma > 0)) {
      throw InputError(cat("not a (1+lambda)-ES state: parent fitness ", fitness, ", index ", index,
                           " (of a population of ", population_, ") and sigma ", sigma));
    }
    parent_ = Eigen::Map<const Eigen::VectorXd>(state.data(), n);
    parent_fitness_ = fitness;
    parent_index_ = static_cast<std::int64_t>(index);
    sigma_ = sigma;
  }

 private:
  GeneSpec genes_;
  int population_;
  std::uint64_t seed_, island_;
  double damping_;
  Eigen::VectorXd parent_;  // genotype in the unit box
  double parent_fitness_ = std::numeric_limits<double>::quiet_NaN();
  std::int64_t parent_index_ = 0;
  double sigma_;
};

}  // namespace

std::unique_ptr<Algorithm> OnePlusLambdaPlugin::make(const AlgorithmContext& context,
                                                     const OnePlusLambdaConfig& config) {
  return std::make_unique<OnePlusLambda>(context, config);
}

}  // namespace evowalk
