#include "openai_es.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "algorithm.hpp"
#include "bits.hpp"
#include "check.hpp"
#include "cmaes.hpp"
#include "error.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {

void require_even_population(const char* kind, const IslandSettings& island) {
  if (island.population % 2 != 0) {
    throw InputError(cat("ga.population (or islands.population): algorithm kind \"", kind,
                         "\" evaluates mirrored pairs and needs an even population, got ",
                         island.population));
  }
}

Eigen::VectorXd initial_es_mean(int n, EsStart start, std::uint64_t seed, std::uint64_t island) {
  if (start == EsStart::kCentre) return Eigen::VectorXd::Constant(n, 0.5);
  RandomStream stream(seed, island, 0, 0, Purpose::kInitial);
  Eigen::VectorXd mean(n);
  for (Eigen::Index k = 0; k < mean.size(); ++k) mean(k) = stream.uniform();
  return mean;
}

namespace {

// The direction of mirrored pair `pair`: n standard normals of its stream.
Eigen::VectorXd pair_direction(int n, std::uint64_t seed, std::uint64_t island,
                               std::int64_t generation, int pair) {
  RandomStream stream(seed, island, static_cast<std::uint64_t>(generation),
                      static_cast<std::uint64_t>(pair), Purpose::kSample);
  Eigen::VectorXd eps(n);
  for (Eigen::Index k = 0; k < eps.size(); ++k) eps(k) = stream.normal();
  return eps;
}

double sign_of(int p) { return p % 2 == 0 ? 1.0 : -1.0; }

}  // namespace

Population mirrored_population(const GeneSpec& genes, int size, const Eigen::VectorXd& mean,
                               const Eigen::VectorXd& sigma, std::uint64_t seed,
                               std::uint64_t island, std::int64_t generation) {
  EVOWALK_CHECK(size % 2 == 0 && mean.size() == genes.size() && sigma.size() == genes.size());
  Population pop = make_population(size, genes.size());
  for (int p = 0; p < size; ++p) {
    pop.set_genome(p, mirrored_individual(genes, mean, sigma, seed, island, generation, p));
    pop.origin[p] = Origin::kOffspring;
  }
  return pop;
}

Genome mirrored_individual(const GeneSpec& genes, const Eigen::VectorXd& mean,
                           const Eigen::VectorXd& sigma, std::uint64_t seed, std::uint64_t island,
                           std::int64_t generation, int p) {
  const Eigen::VectorXd eps = pair_direction(genes.size(), seed, island, generation, p / 2);
  Eigen::VectorXd x = mean + sign_of(p) * sigma.cwiseProduct(eps);
  repair_into_unit_box(x);
  return decode_genotype(x, genes);
}

Eigen::MatrixXd mirrored_steps(const Population& evaluated, const GeneSpec& genes,
                               const Eigen::VectorXd& mean, const Eigen::VectorXd& sigma,
                               std::uint64_t seed, std::uint64_t island, std::int64_t generation) {
  const int n = genes.size();
  const double longest = std::sqrt(n) + 2.0 * n / (n + 2.0);
  Eigen::MatrixXd steps(n, evaluated.size());
  for (int p = 0; p < evaluated.size(); ++p) {
    if (evaluated.origin[p] != Origin::kMigrant) {
      steps.col(p) = sign_of(p) * pair_direction(n, seed, island, generation, p / 2);
      continue;
    }
    Eigen::VectorXd z = (encode_genome(evaluated.genome(p), genes) - mean).cwiseQuotient(sigma);
    const double length = z.norm();
    if (length > longest) z *= longest / length;
    steps.col(p) = z;
  }
  return steps;
}

Eigen::VectorXd centred_ranks(const Population& evaluated,
                              std::span<const Evaluation> evaluations) {
  const int size = evaluated.size();
  EVOWALK_CHECK(size >= 2);
  const bool judged = std::ssize(evaluations) == size;
  std::vector<double> key(static_cast<std::size_t>(size));
  for (int p = 0; p < size; ++p) {
    const double f = evaluated.fitness[p];
    const bool counts = !std::isnan(f) && (!judged || evaluations[p].valid);
    key[p] = counts ? f : -std::numeric_limits<double>::infinity();
  }
  std::vector<int> order(static_cast<std::size_t>(size));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  Eigen::VectorXd ranks(size);
  for (int from = 0; from < size;) {
    int to = from + 1;
    while (to < size && key[order[to]] == key[order[from]]) ++to;
    // Ranks from .. to - 1 tie: each gets their mean, so a flat landscape gives no gradient.
    const double mean_rank = (from + to - 1) / 2.0;
    for (int r = from; r < to; ++r) ranks(order[r]) = mean_rank / (size - 1) - 0.5;
    from = to;
  }
  return ranks;
}

namespace {

constexpr double kBeta1 = 0.9;
constexpr double kBeta2 = 0.999;
constexpr double kAdamEpsilon = 1e-8;

class OpenAiEs final : public Algorithm {
 public:
  OpenAiEs(const AlgorithmContext& c, const OpenAiEsConfig& config)
      : genes_(c.genes),
        population_(c.island_settings.population),
        seed_(c.seed),
        island_(c.island),
        config_(config),
        mean_(initial_es_mean(genes_.size(), config.start, seed_, island_)),
        m_(Eigen::VectorXd::Zero(genes_.size())),
        v_(Eigen::VectorXd::Zero(genes_.size())) {}

  Population initial() override { return draw(0); }

  // One Adam step along the ranked gradient of generation `generation`, drawn from the state.
  void tell(const Population& evaluated, std::span<const Evaluation> evaluations,
            std::int64_t generation) override {
    EVOWALK_CHECK(evaluated.size() == population_ && generation == steps_);
    const Eigen::MatrixXd steps =
        mirrored_steps(evaluated, genes_, mean_, sigmas(), seed_, island_, generation);
    const Eigen::VectorXd ranks = centred_ranks(evaluated, evaluations);
    Eigen::VectorXd gradient = Eigen::VectorXd::Zero(genes_.size());
    for (int p = 0; p < population_; ++p) gradient += ranks(p) * steps.col(p);
    gradient /= population_;
    const Eigen::VectorXd descent =
        -gradient + config_.weight_decay * (mean_.array() - 0.5).matrix();
    ++steps_;
    const double t = static_cast<double>(steps_);
    const double a =
        config_.stepsize * std::sqrt(1 - std::pow(kBeta2, t)) / (1 - std::pow(kBeta1, t));
    m_ = kBeta1 * m_ + (1 - kBeta1) * descent;
    v_ = kBeta2 * v_ + (1 - kBeta2) * descent.cwiseProduct(descent);
    mean_ -= a * m_.cwiseQuotient((v_.array().sqrt() + kAdamEpsilon).matrix());
    mean_ = mean_.cwiseMax(0.0).cwiseMin(1.0);
  }

  Population next(const Population& evaluated, std::int64_t generation) override {
    EVOWALK_CHECK(generation >= 1 && evaluated.size() == population_);
    return draw(generation);
  }

  Genome regenerate(int p, std::int64_t generation) const override {
    EVOWALK_CHECK(p >= 0 && p < population_ && generation == steps_);
    return mirrored_individual(genes_, mean_, sigmas(), seed_, island_, generation, p);
  }

  int state_size() const override { return 3 * genes_.size() + 2; }

  std::vector<double> state() const override {
    std::vector<double> s(mean_.begin(), mean_.end());
    s.push_back(config_.sigma);
    s.insert(s.end(), m_.begin(), m_.end());
    s.insert(s.end(), v_.begin(), v_.end());
    s.push_back(static_cast<double>(steps_));
    return s;
  }

  std::vector<StateField> state_layout() const override {
    const int n = genes_.size();
    return {{"mean", n}, {"sigma", 1}, {"adam_m", n}, {"adam_v", n}, {"steps", 1}};
  }

  void restore(std::span<const double> state, std::int64_t generation) override {
    EVOWALK_CHECK(std::ssize(state) == state_size());
    const int n = genes_.size();
    const auto refuse = [](const std::string& damage) {
      throw InputError(cat("not an OpenAI-ES state: ", damage));
    };
    const Eigen::Map<const Eigen::VectorXd> mean(state.data(), n), m(state.data() + n + 1, n),
        v(state.data() + 2 * n + 1, n);
    const double sigma = state[static_cast<std::size_t>(n)];
    const double steps = state.back();
    if (!((mean.array() >= 0).all() && (mean.array() <= 1).all())) {
      refuse("its mean is not in the unit box");
    }
    if (!same_bits(sigma, config_.sigma)) {
      refuse(cat("its sigma is ", sigma, ", not openai_es.sigma = ", config_.sigma));
    }
    if (!m.allFinite()) refuse("Adam's first moment is not finite");
    if (!(v.allFinite() && (v.array() >= 0).all())) {
      refuse("Adam's second moment is not finite and non-negative");
    }
    if (steps != static_cast<double>(generation + 1)) {
      refuse(
          cat("its step count is ", steps, ", not ", generation + 1, " (one step per generation)"));
    }
    mean_ = mean;
    m_ = m;
    v_ = v;
    steps_ = generation + 1;
  }

 private:
  Eigen::VectorXd sigmas() const { return Eigen::VectorXd::Constant(genes_.size(), config_.sigma); }

  Population draw(std::int64_t generation) const {
    return mirrored_population(genes_, population_, mean_, sigmas(), seed_, island_, generation);
  }

  GeneSpec genes_;
  int population_;
  std::uint64_t seed_, island_;
  OpenAiEsConfig config_;
  // State.
  Eigen::VectorXd mean_;  // in the unit box
  Eigen::VectorXd m_, v_;
  std::int64_t steps_ = 0;
};

}  // namespace

std::unique_ptr<Algorithm> OpenAiEsPlugin::make(const AlgorithmContext& context,
                                                const OpenAiEsConfig& config) {
  require_even_population(kName, context.island_settings);
  return std::make_unique<OpenAiEs>(context, config);
}

void OpenAiEsPlugin::check(const IslandSettings& island, const OpenAiEsConfig&) {
  require_even_population(kName, island);
}

}  // namespace evowalk
