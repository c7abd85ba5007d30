#include "ga.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <utility>

#include "algorithm.hpp"
#include "check.hpp"

namespace evowalk {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

// The value a fitness is ranked by: an unevaluated individual (NaN) ranks below every other.
double rank_key(double fitness) { return std::isnan(fitness) ? kMinusInf : fitness; }

// The permutation block starting at gene k, or nullptr if gene k is real-valued; aborts if k
// lies inside a block, which would mean a block was entered in the middle.
const PermutationBlock* block_at(const GeneSpec& spec, int k) {
  const PermutationBlock* block = spec.block_of(k);
  EVOWALK_CHECK(block == nullptr || (block->first == k && block->size >= 1));
  return block;
}

// Uniform Fisher-Yates shuffle of n values in place.
void shuffle(double* first, int n, RandomStream& stream) {
  for (int i = n - 1; i > 0; --i) {
    const int j = stream.below(i + 1);
    std::swap(first[i], first[j]);
  }
}

// A normal step of sigma times the gene's range, reflected at the bound it crossed and clamped
// if a large step crossed the opposite bound too.
double gaussian_step(double value, const Gene& gene, double sigma, RandomStream& stream) {
  double x = value + sigma * (gene.upper - gene.lower) * stream.normal();
  if (x < gene.lower) {
    x = 2.0 * gene.lower - x;
  } else if (x > gene.upper) {
    x = 2.0 * gene.upper - x;
  }
  return std::clamp(x, gene.lower, gene.upper);
}

// A population of settings.population whose first settings.elitism rows are prev's fittest,
// copied bit for bit with their fitness (parents {index, -1}); the other rows are
// make_population's.
Population with_elites(const Population& prev, const GeneSpec& spec,
                       const IslandSettings& settings) {
  EVOWALK_CHECK(settings.population >= 1);
  EVOWALK_CHECK(settings.elitism >= 0 && settings.elitism <= settings.population);
  EVOWALK_CHECK(prev.size() >= 1 && prev.size() >= settings.elitism);
  EVOWALK_CHECK(prev.genomes.cols() == spec.size());
  EVOWALK_CHECK(prev.fitness.size() == prev.size());
  Population next = make_population(settings.population, spec.size());
  const std::vector<int> elites = elite_indices(prev.fitness, settings.elitism);
  for (int e = 0; e < settings.elitism; ++e) {
    const int from = elites[e];
    next.genomes.row(e) = prev.genomes.row(from);
    next.fitness[e] = prev.fitness[from];
    next.origin[e] = Origin::kElite;
    next.parents[e] = {from, -1};
  }
  return next;
}

}  // namespace

const char* crossover_kind_name(CrossoverKind kind) { return name_of(kCrossoverKindNames, kind); }

std::optional<CrossoverKind> parse_crossover_kind(std::string_view name) {
  return parse_name(kCrossoverKindNames, name);
}

const char* mutation_kind_name(MutationKind kind) { return name_of(kMutationKindNames, kind); }

std::optional<MutationKind> parse_mutation_kind(std::string_view name) {
  return parse_name(kMutationKindNames, name);
}

void check_ga_config(const GaConfig& config) {
  EVOWALK_CHECK(config.tournament_size >= 1);
  EVOWALK_CHECK(config.mutation_rate >= 0 && config.mutation_rate <= 1);
  EVOWALK_CHECK(std::isfinite(config.mutation_sigma) && config.mutation_sigma >= 0);
  EVOWALK_CHECK(std::isfinite(config.boost) && config.boost >= 0);
  EVOWALK_CHECK(!std::isnan(config.boost_below));
}

int tournament_select(const Eigen::VectorXd& fitness, int size, RandomStream& stream) {
  EVOWALK_CHECK(fitness.size() >= 1 && size >= 1);
  const auto n = static_cast<int>(fitness.size());
  int best = stream.below(n);
  for (int i = 1; i < size; ++i) {
    const int candidate = stream.below(n);
    // Strictly better only, so a tie stays with the earliest drawn.
    if (rank_key(fitness[candidate]) > rank_key(fitness[best])) best = candidate;
  }
  return best;
}

Genome uniform_crossover(const Genome& a, const Genome& b, const GeneSpec& spec,
                         RandomStream& stream) {
  const int n = spec.size();
  EVOWALK_CHECK(std::ssize(a) == n && std::ssize(b) == n);
  Genome child = a;
  for (int k = 0; k < spec.size();) {
    const PermutationBlock* block = block_at(spec, k);
    const int width = block == nullptr ? 1 : block->size;
    if (stream.uniform() < 0.5) {
      std::copy(b.begin() + k, b.begin() + k + width, child.begin() + k);
    }
    k += width;
  }
  return child;
}

void mutate(Genome& genome, const GeneSpec& spec, const GaConfig& config, double rate,
            RandomStream& stream) {
  EVOWALK_CHECK(std::ssize(genome) == spec.size());
  EVOWALK_CHECK(rate >= 0 && rate <= 1);
  for (int k = 0; k < spec.size();) {
    const PermutationBlock* block = block_at(spec, k);
    const bool hit = stream.uniform() < rate;
    if (block != nullptr) {
      if (hit) shuffle(genome.data() + k, block->size, stream);
      k += block->size;
      continue;
    }
    if (hit) {
      const Gene& gene = spec.genes[k];
      genome[k] = config.mutation == MutationKind::kReset
                      ? stream.uniform(gene.lower, gene.upper)
                      : gaussian_step(genome[k], gene, config.mutation_sigma, stream);
    }
    ++k;
  }
}

double effective_mutation_rate(const GaConfig& config, double previous_best) {
  // Written so that NaN (nothing evaluated) counts as below the threshold.
  if (!(previous_best >= config.boost_below)) {
    return std::min(1.0, config.mutation_rate + config.boost);
  }
  return config.mutation_rate;
}

Population next_generation(const Population& prev, const GeneSpec& spec,
                           const IslandSettings& settings, const GaConfig& config,
                           std::uint64_t seed, std::uint64_t island, std::uint64_t generation) {
  EVOWALK_CHECK(generation >= 1);
  check_ga_config(config);
  Population next = with_elites(prev, spec, settings);

  double best = kMinusInf;
  for (Eigen::Index p = 0; p < prev.fitness.size(); ++p)
    best = std::max(best, rank_key(prev.fitness[p]));
  const double rate = effective_mutation_rate(config, best);

  for (int p = settings.elitism; p < settings.population; ++p) {
    RandomStream selection(seed, island, generation, p, Purpose::kSelection);
    const int a = tournament_select(prev.fitness, config.tournament_size, selection);
    std::int64_t second = -1;
    Genome child;
    if (config.crossover == CrossoverKind::kUniform) {
      const int b = tournament_select(prev.fitness, config.tournament_size, selection);
      RandomStream crossover(seed, island, generation, p, Purpose::kCrossover);
      child = uniform_crossover(prev.genome(a), prev.genome(b), spec, crossover);
      second = b;
    } else {
      child = prev.genome(a);
    }
    RandomStream mutation(seed, island, generation, p, Purpose::kMutation);
    mutate(child, spec, config, rate, mutation);
    next.set_genome(p, child);
    next.origin[p] = Origin::kOffspring;
    next.parents[p] = {a, second};
  }
  return next;
}

Population random_search_generation(const Population& prev, const GeneSpec& spec,
                                    const IslandSettings& settings, std::uint64_t seed,
                                    std::uint64_t island, std::uint64_t generation) {
  EVOWALK_CHECK(generation >= 1);
  Population next = with_elites(prev, spec, settings);
  for (int p = settings.elitism; p < settings.population; ++p) {
    RandomStream stream(seed, island, generation, p, Purpose::kInitial);
    next.set_genome(p, random_genome(spec, stream));
  }
  return next;
}

namespace {

// An algorithm whose next generation is a function of the population alone (no state): its
// generation 0 is random_population's, each next one `breed`'s, from the island's settings and
// its own.
template <typename Config,
          Population (*breed)(const Population&, const GeneSpec&, const IslandSettings&,
                              const Config&, std::uint64_t, std::uint64_t, std::uint64_t)>
class Stateless final : public Algorithm {
 public:
  Stateless(const AlgorithmContext& c, const Config& config)
      : genes_(c.genes),
        settings_(c.island_settings),
        config_(config),
        seed_(c.seed),
        island_(c.island) {}
  Population initial() override {
    return random_population(genes_, settings_.population, seed_, island_);
  }
  Population next(const Population& evaluated, std::int64_t generation) override {
    return breed(evaluated, genes_, settings_, config_, seed_, island_, generation);
  }

 private:
  GeneSpec genes_;
  IslandSettings settings_;
  Config config_;
  std::uint64_t seed_, island_;
};

Population random_search_breed(const Population& prev, const GeneSpec& spec,
                               const IslandSettings& settings, const NoConfig&, std::uint64_t seed,
                               std::uint64_t island, std::uint64_t generation) {
  return random_search_generation(prev, spec, settings, seed, island, generation);
}

}  // namespace

std::unique_ptr<Algorithm> GaPlugin::make(const AlgorithmContext& context, const GaConfig& config) {
  return std::make_unique<Stateless<GaConfig, next_generation>>(context, config);
}

std::unique_ptr<Algorithm> RandomSearchPlugin::make(const AlgorithmContext& context,
                                                    const NoConfig& config) {
  return std::make_unique<Stateless<NoConfig, random_search_breed>>(context, config);
}

}  // namespace evowalk
