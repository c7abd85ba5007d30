#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "fields.hpp"
#include "genome.hpp"
#include "names.hpp"
#include "population.hpp"
#include "random.hpp"

namespace evowalk {

// How an offspring combines its two parents (kNone: a copy of the first).
enum class CrossoverKind { kUniform, kNone };
inline constexpr std::array<Named<CrossoverKind>, 2> kCrossoverKindNames = {{
    {CrossoverKind::kUniform, "uniform"},
    {CrossoverKind::kNone, "none"},
}};
// Its name as job files spell it, and the kind of a name (nullopt if none).
const char* crossover_kind_name(CrossoverKind kind);
std::optional<CrossoverKind> parse_crossover_kind(std::string_view name);

// How a mutated real gene changes: a fresh uniform draw or a normal step.
enum class MutationKind { kReset, kGaussian };
inline constexpr std::array<Named<MutationKind>, 2> kMutationKindNames = {{
    {MutationKind::kReset, "reset"},
    {MutationKind::kGaussian, "gaussian"},
}};
// Its name as job files spell it, and the kind of a name (nullopt if none).
const char* mutation_kind_name(MutationKind kind);
std::optional<MutationKind> parse_mutation_kind(std::string_view name);

// The `[ga]` table: the GA's operators; the defaults are the seed's. The population and its
// elites are the island's (IslandSettings), which the GA reads beside it.
struct GaConfig {
  int tournament_size = 3;
  CrossoverKind crossover = CrossoverKind::kUniform;
  MutationKind mutation = MutationKind::kReset;
  // Probability per gene; a permutation block counts as one gene.
  double mutation_rate = 0.05;
  // Gaussian mutation: standard deviation as a fraction of the gene's range.
  double mutation_sigma = 0.1;
  // Added to the rate while the previous generation's best fitness is below boost_below.
  double boost = 0.1;
  double boost_below = 0.08;
  bool operator==(const GaConfig&) const = default;
};

// Its keys (fields.hpp).
void fields(const GaConfig&, auto&& visit) {
  visit("tournament_size", &GaConfig::tournament_size, 1, 10'000'000);
  visit("crossover", &GaConfig::crossover, choices(kCrossoverKindNames));
  visit("mutation", &GaConfig::mutation, choices(kMutationKindNames));
  visit("mutation_rate", &GaConfig::mutation_rate, 0, 1);
  visit("mutation_sigma", &GaConfig::mutation_sigma, 0, 10);
  visit("boost", &GaConfig::boost, 0, 1);
  visit("boost_below", &GaConfig::boost_below, -1e12, 1e12);
}

// Aborts unless the configuration is internally consistent (the job-file reader checks input).
void check_ga_config(const GaConfig& config);

// Index of the winner of a tournament of `size` uniform draws with replacement from
// 0..fitness.size()-1: the fittest wins, ties go to the earliest drawn, NaN counts as -inf.
int tournament_select(const Eigen::VectorXd& fitness, int size, RandomStream& stream);

// A child taking each real gene from a or b with probability 1/2 and each permutation block as a
// unit from one of them with probability 1/2.
Genome uniform_crossover(const Genome& a, const Genome& b, const GeneSpec& spec,
                         RandomStream& stream);

// Mutates each real gene with probability `rate` (kReset: a uniform draw in its range;
// kGaussian: a normal step of sigma times its range, reflected at the bounds, then clamped) and
// re-shuffles each permutation block as a unit with probability `rate`.
void mutate(Genome& genome, const GeneSpec& spec, const GaConfig& config, double rate,
            RandomStream& stream);

// The mutation rate plus the boost (capped at 1) while previous_best is below boost_below or NaN.
double effective_mutation_rate(const GaConfig& config, double previous_best);

// Generation `generation` from the evaluated generation before it: the island.elitism fittest
// copied bit for bit with their fitness (parents {index, -1}), then offspring of two tournament
// winners {a, b} (without crossover a copy of a, parents {a, -1}), mutated at the effective rate;
// offspring p draws only from streams (seed, island, generation, p, purpose).
Population next_generation(const Population& prev, const GeneSpec& spec,
                           const IslandSettings& settings, const GaConfig& config,
                           std::uint64_t seed, std::uint64_t island, std::uint64_t generation);

// Random search's generation `generation`: the settings.elitism fittest of prev copied as
// next_generation copies them, then individuals drawn by random_genome, individual p from stream
// (seed, island, generation, p, kInitial): origin kRandom, no parents. Generation 0 is
// random_population's, so the GA and random search start from the same walkers.
Population random_search_generation(const Population& prev, const GeneSpec& spec,
                                    const IslandSettings& settings, std::uint64_t seed,
                                    std::uint64_t island, std::uint64_t generation);

struct AlgorithmContext;
class Algorithm;

// The seed's GA as a plug-in (registry.hpp): elitism, tournaments, crossover and mutation.
struct GaPlugin {
  static constexpr const char* kName = "ga";
  using Config = GaConfig;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context, const GaConfig& config);
};

// Random search, the GA's baseline: its elites kept, every other individual drawn afresh. It
// reads only the island-level settings.
struct RandomSearchPlugin {
  static constexpr const char* kName = "random_search";
  using Config = NoConfig;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context, const NoConfig& config);
};

}  // namespace evowalk
