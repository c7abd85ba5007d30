#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "genome.hpp"
#include "names.hpp"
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

// How an individual came into its generation; stored as one byte per individual in the log.
enum class Origin : std::int8_t { kRandom = 0, kElite = 1, kOffspring = 2, kMigrant = 3 };
// In value order: the log lists them by value (population/origin's names).
inline constexpr std::array<Named<Origin>, 4> kOriginNames = {{
    {Origin::kRandom, "random"},
    {Origin::kElite, "elite"},
    {Origin::kOffspring, "offspring"},
    {Origin::kMigrant, "migrant"},
}};
static_assert(in_value_order(kOriginNames));
const char* origin_name(Origin origin);

// The `[ga]` table; the defaults are the seed's.
struct GaConfig {
  int population = 30;
  int elitism = 5;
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
  // Evaluate elites again instead of reusing their results; the evaluator's business, since
  // next_generation copies an elite's fitness either way.
  bool reevaluate_elites = false;
};

// One island's population as parallel arrays (rows = individuals), which map one-to-one onto
// HDF5 datasets and MPI buffers.
struct Population {
  using GenomeMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  GenomeMatrix genomes;     // size x genes
  Eigen::VectorXd fitness;  // NaN = not evaluated yet
  std::vector<Origin> origin;
  // Indices into the previous generation (of the same island); -1 = none.
  std::vector<std::array<std::int64_t, 2>> parents;

  // Number of individuals.
  int size() const { return static_cast<int>(genomes.rows()); }
  // The genome of individual p as a plain value.
  Genome genome(Eigen::Index p) const;
  // Overwrites the genome of individual p; the genome must have one value per column.
  void set_genome(Eigen::Index p, const Genome& genome);
};

// A population of `size` zero genomes of `genes` genes, fitness NaN, origin kRandom, no parents.
Population make_population(int size, int genes);

// Aborts unless the configuration is internally consistent (the job-file reader checks input).
void check_ga_config(const GaConfig& config);

// Generation 0: individual p drawn by random_genome from stream (seed, island, 0, p, kInitial),
// origin kRandom, no parents, fitness NaN.
Population random_population(const GeneSpec& spec, int size, std::uint64_t seed,
                             std::uint64_t island);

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

// Indices of the `count` fittest individuals, best first, ties by lower index, NaN as -inf.
std::vector<int> elite_indices(const Eigen::VectorXd& fitness, int count);

// Generation `generation` from the evaluated generation before it: the config.elitism fittest
// copied bit for bit with their fitness (parents {index, -1}), then offspring of two tournament
// winners {a, b} (without crossover a copy of a, parents {a, -1}), mutated at the effective rate;
// offspring p draws only from streams (seed, island, generation, p, purpose).
Population next_generation(const Population& prev, const GeneSpec& spec, const GaConfig& config,
                           std::uint64_t seed, std::uint64_t island, std::uint64_t generation);

// Random search's generation `generation`: the config.elitism fittest of prev copied as
// next_generation copies them, then individuals drawn by random_genome, individual p from stream
// (seed, island, generation, p, kInitial): origin kRandom, no parents. Generation 0 is
// random_population's, so the GA and random search start from the same walkers.
Population random_search_generation(const Population& prev, const GeneSpec& spec,
                                    const GaConfig& config, std::uint64_t seed,
                                    std::uint64_t island, std::uint64_t generation);

}  // namespace evowalk
